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

/// A channel group: a layer name and its (channel name, data) pairs.
type Group<T> = (String, Vec<(String, T)>);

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

/// Regroups channels under new (layer, channel) names, keeping the order of first appearance.
fn regroup<T>(
    channels: impl IntoIterator<Item = (String, String, T)>,
    rename: impl Fn(&str, &str) -> (String, String),
) -> Vec<Group<T>> {
    let mut layers: Vec<Group<T>> = Vec::new();
    for (layer, channel, value) in channels {
        let (layer, channel) = rename(&layer, &channel);
        match layers.iter_mut().find(|(name, _)| *name == layer) {
            Some((_, list)) => list.push((channel, value)),
            None => layers.push((layer, vec![(channel, value)])),
        }
    }
    layers
}

fn flatten(layers: Vec<Layer>) -> Vec<(String, String, Vec<f32>)> {
    layers
        .into_iter()
        .flat_map(|layer| {
            let name = layer.name;
            layer
                .channels
                .into_iter()
                .map(move |(channel, values)| (name.clone(), channel, values))
        })
        .collect()
}

fn layers_of(groups: Vec<Group<Vec<f32>>>) -> Vec<Layer> {
    groups
        .into_iter()
        .map(|(name, channels)| Layer { name, channels })
        .collect()
}

/// Bounce's layers as a file names them.
pub fn to_file(layers: Vec<Layer>) -> Vec<Layer> {
    layers_of(regroup(flatten(layers), |l, c| {
        let (l, c) = file_name(l, c);
        (l.to_owned(), c.to_owned())
    }))
}

/// A file's layers (current or old names) as bounce names them, sorted by name as
/// `read_exr_layers` sorts them, so files of either naming compare equal.
pub fn from_file(layers: Vec<Layer>) -> Vec<Layer> {
    let mut layers = layers_of(regroup(flatten(layers), |l, c| {
        let (l, c) = our_name(l, c);
        (l.to_owned(), c.to_owned())
    }));
    layers.sort_by(|a, b| a.name.cmp(&b.name));
    layers
}

/// A file's layer list (names and channels, from its header) as bounce names it, sorted
/// like [`from_file`].
pub fn info_from_file(layers: Vec<(String, Vec<String>)>) -> Vec<(String, Vec<String>)> {
    let channels = layers
        .into_iter()
        .flat_map(|(layer, channels)| channels.into_iter().map(move |c| (layer.clone(), c, ())));
    let mut layers: Vec<(String, Vec<String>)> = regroup(channels, |l, c| {
        let (l, c) = our_name(l, c);
        (l.to_owned(), c.to_owned())
    })
    .into_iter()
    .map(|(name, channels)| (name, channels.into_iter().map(|(c, ())| c).collect()))
    .collect();
    layers.sort_by(|a, b| a.0.cmp(&b.0));
    layers
}

/// Writes bounce's film layers under the file names ([`write_exr_layers`] otherwise).
pub fn write_film_exr(
    path: &Path,
    width: u32,
    height: u32,
    layers: &[Layer],
    metadata: &Metadata,
) -> Result<(), OutputError> {
    write_exr_layers(path, width, height, &to_file(layers.to_vec()), metadata)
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
