//! The names bounce's film layers have in its EXR files: those Blender, tev, DJV and OIDN
//! tooling read. The beauty is `R`, `G`, `B`, `A`; the albedo AOV `Albedo.R/G/B`; the normal
//! `N.X/Y/Z`; depth the bare channel `Z`; the per-pixel sample count the bare channel
//! `samples`. Inside bounce (the film, merge) the layers keep their own names (`albedo`,
//! `normal`, `depth.Z`, `samples.Y`), which are also what files written before used: the
//! readers here accept both, so old renders still merge.

use std::path::Path;

use super::exr_layers::{read_exr_info, read_exr_layers, write_exr_layers, ExrInfo, Layer};
use super::{Metadata, OutputError};

/// A channel's (layer, channel) name; "" is the main layer, whose channels carry no prefix.
type ChannelName = (&'static str, &'static str);

/// Bounce's (layer, channel) and the (layer, channel) written to files.
const RENAMES: [(ChannelName, ChannelName); 8] = [
    (("albedo", "R"), ("Albedo", "R")),
    (("albedo", "G"), ("Albedo", "G")),
    (("albedo", "B"), ("Albedo", "B")),
    (("normal", "X"), ("N", "X")),
    (("normal", "Y"), ("N", "Y")),
    (("normal", "Z"), ("N", "Z")),
    (("depth", "Z"), ("", "Z")),
    (("samples", "Y"), ("", "samples")),
];

/// The file's (layer, channel) for bounce's.
fn file_name<'a>(layer: &'a str, channel: &'a str) -> (&'a str, &'a str) {
    RENAMES
        .iter()
        .find(|(ours, _)| *ours == (layer, channel))
        .map_or((layer, channel), |(_, file)| *file)
}

/// Bounce's (layer, channel) for a file's, under the current names or the old ones.
fn our_name<'a>(layer: &'a str, channel: &'a str) -> (&'a str, &'a str) {
    RENAMES
        .iter()
        .find(|(_, file)| *file == (layer, channel))
        .map_or((layer, channel), |(ours, _)| *ours)
}

/// The channels of `layers` regrouped under `rename`d (layer, channel) names, layers in the
/// order their first channel appears. The channel data moves, it is not copied.
fn regroup(
    layers: Vec<Layer>,
    rename: impl for<'a> Fn(&'a str, &'a str) -> (&'a str, &'a str),
) -> Vec<Layer> {
    let mut out: Vec<Layer> = Vec::new();
    for Layer { name, channels } in layers {
        for (channel, values) in channels {
            let (layer, channel) = rename(&name, &channel);
            let channel = (channel.to_owned(), values);
            match out.iter_mut().find(|l| l.name == layer) {
                Some(l) => l.channels.push(channel),
                None => out.push(Layer {
                    name: layer.to_owned(),
                    channels: vec![channel],
                }),
            }
        }
    }
    out
}

/// Bounce's layers as a file names them.
pub fn to_file(layers: Vec<Layer>) -> Vec<Layer> {
    regroup(layers, file_name)
}

/// A file's layers (current or old names) as bounce names them, sorted by name as
/// `read_exr_layers` sorts them, so files of either naming compare equal.
pub fn from_file(layers: Vec<Layer>) -> Vec<Layer> {
    let mut layers = regroup(layers, our_name);
    layers.sort_by(|a, b| a.name.cmp(&b.name));
    layers
}

/// A file's layer list (names and channels, from its header) as bounce names it, sorted
/// like [`from_file`].
pub fn info_from_file(layers: Vec<(String, Vec<String>)>) -> Vec<(String, Vec<String>)> {
    let empty = layers
        .into_iter()
        .map(|(name, channels)| Layer {
            name,
            channels: channels.into_iter().map(|c| (c, Vec::new())).collect(),
        })
        .collect();
    from_file(empty)
        .into_iter()
        .map(|l| (l.name, l.channels.into_iter().map(|(c, _)| c).collect()))
        .collect()
}

/// Writes bounce's film layers under the file names ([`write_exr_layers`] otherwise). Takes
/// the layers by value: renaming moves their data instead of copying a whole film.
pub fn write_film_exr(
    path: &Path,
    width: u32,
    height: u32,
    layers: Vec<Layer>,
    metadata: &Metadata,
) -> Result<(), OutputError> {
    write_exr_layers(path, width, height, &to_file(layers), metadata)
}

/// Reads a film written by [`write_film_exr`], or by an older bounce, under bounce's names.
pub fn read_film_exr(path: &Path) -> Result<(u32, u32, Vec<Layer>, Metadata), OutputError> {
    let (width, height, layers, metadata) = read_exr_layers(path)?;
    Ok((width, height, from_file(layers), metadata))
}

/// The header of such a film, its layers under bounce's names.
pub fn read_film_exr_info(path: &Path) -> Result<ExrInfo, OutputError> {
    let info = read_exr_info(path)?;
    Ok(ExrInfo {
        layers: info_from_file(info.layers),
        ..info
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer(name: &str, channels: &[&str]) -> Layer {
        Layer {
            name: name.into(),
            channels: channels
                .iter()
                .enumerate()
                .map(|(i, c)| (c.to_string(), vec![i as f32]))
                .collect(),
        }
    }

    fn ours() -> Vec<Layer> {
        vec![
            layer("", &["R", "G", "B", "A"]),
            layer("albedo", &["R", "G", "B"]),
            layer("normal", &["X", "Y", "Z"]),
            layer("depth", &["Z"]),
            layer("samples", &["Y"]),
        ]
    }

    fn names(layers: &[Layer]) -> Vec<String> {
        layers
            .iter()
            .flat_map(|l| {
                l.channels.iter().map(|(c, _)| {
                    if l.name.is_empty() {
                        c.clone()
                    } else {
                        format!("{}.{c}", l.name)
                    }
                })
            })
            .collect()
    }

    #[test]
    fn files_get_the_names_other_tools_read() {
        let file = to_file(ours());
        assert_eq!(
            names(&file),
            [
                "R", "G", "B", "A", "Z", "samples", "Albedo.R", "Albedo.G", "Albedo.B", "N.X",
                "N.Y", "N.Z"
            ]
            .map(String::from)
        );
        // Values travel with their channels.
        let depth = file.iter().find(|l| l.name.is_empty()).unwrap();
        assert_eq!(depth.channel("Z"), Some(&[0.0][..]));
    }

    #[test]
    fn both_the_new_and_the_old_names_read_back() {
        // Ours sorted by name is what either naming reads back as.
        let mut expected = ours();
        expected.sort_by(|a, b| a.name.cmp(&b.name));
        assert_eq!(from_file(to_file(ours())), expected);
        assert_eq!(from_file(ours()), expected);
        let info = info_from_file(vec![
            ("".into(), vec!["R".into(), "Z".into(), "samples".into()]),
            ("N".into(), vec!["X".into()]),
            ("albedo".into(), vec!["R".into()]),
        ]);
        assert_eq!(
            info,
            vec![
                ("".to_string(), vec!["R".to_string()]),
                ("albedo".into(), vec!["R".into()]),
                ("depth".into(), vec!["Z".into()]),
                ("normal".into(), vec!["X".into()]),
                ("samples".into(), vec!["Y".into()]),
            ]
        );
    }
}
