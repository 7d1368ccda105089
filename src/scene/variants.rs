//! `KHR_materials_variants`: named alternative sets of materials (a chair in two fabrics).
//! The document lists the variants' names; each primitive maps some of them to another
//! material than its own. bounce renders one variant, chosen by name or index, or by default
//! the primitives' own materials, which the extension says are what a viewer shows first.

use gltf::json::{self, Value};

/// The extension's name, in documents and primitives.
pub const EXTENSION: &str = "KHR_materials_variants";

/// The variants' names, in document order (unnamed ones as "variant N").
pub fn names(root: &json::Root) -> Vec<String> {
    let variants = root
        .extensions
        .as_ref()
        .and_then(|e| e.others.get(EXTENSION))
        .and_then(|v| v.get("variants"))
        .and_then(Value::as_array);
    variants.map_or_else(Vec::new, |list| {
        list.iter()
            .enumerate()
            .map(|(i, v)| {
                v.get("name")
                    .and_then(Value::as_str)
                    .map_or_else(|| format!("variant {i}"), str::to_owned)
            })
            .collect()
    })
}

/// The index of the variant `choice` names among `names`: its name, else its index. The
/// error lists what there is.
pub fn find(names: &[String], choice: &str) -> Result<usize, String> {
    if let Some(i) = super::named_or_numbered(names, choice) {
        return Ok(i);
    }
    Err(if names.is_empty() {
        format!("there is no material variant {choice:?}: the file defines none")
    } else {
        let quoted: Vec<String> = names.iter().map(|n| format!("{n:?}")).collect();
        format!(
            "there is no material variant {choice:?}; the variants are {} (or their index from 0)",
            quoted.join(", ")
        )
    })
}

/// The material primitive `prim` has in variant `variant`, when one of its mappings names
/// it; a malformed mapping is an error naming what is wrong.
pub fn material(prim: &json::mesh::Primitive, variant: usize) -> Result<Option<usize>, String> {
    let Some(extension) = prim
        .extensions
        .as_ref()
        .and_then(|e| e.others.get(EXTENSION))
    else {
        return Ok(None);
    };
    let mappings = extension
        .get("mappings")
        .and_then(Value::as_array)
        .ok_or_else(|| format!("{EXTENSION} has no mappings array"))?;
    for (i, mapping) in mappings.iter().enumerate() {
        let index = |v: &Value| v.as_u64().map(|n| n as usize);
        let variants = mapping
            .get("variants")
            .and_then(Value::as_array)
            .ok_or_else(|| format!("{EXTENSION} mapping {i} has no variants array"))?;
        if variants.iter().any(|v| index(v) == Some(variant)) {
            let material = mapping
                .get("material")
                .and_then(index)
                .ok_or_else(|| format!("{EXTENSION} mapping {i} has no material index"))?;
            return Ok(Some(material));
        }
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn root(json: serde_json::Value) -> json::Root {
        serde_json::from_value(json).unwrap()
    }

    fn primitive(extension: serde_json::Value) -> json::mesh::Primitive {
        serde_json::from_value(serde_json::json!({
            "attributes": {"POSITION": 0},
            "extensions": {EXTENSION: extension}
        }))
        .unwrap()
    }

    #[test]
    fn variants_are_found_by_name_or_index_and_a_wrong_one_lists_them() {
        let root = root(serde_json::json!({
            "asset": {"version": "2.0"},
            "extensions": {EXTENSION: {"variants": [{"name": "Mango"}, {}, {"name": "2"}]}}
        }));
        let names = names(&root);
        assert_eq!(names, ["Mango", "variant 1", "2"]);
        assert_eq!(find(&names, "Mango"), Ok(0));
        assert_eq!(find(&names, "1"), Ok(1));
        // A name wins over an index that reads the same.
        assert_eq!(find(&names, "2"), Ok(2));
        let error = find(&names, "Peacock").unwrap_err();
        assert!(error.contains("\"Peacock\"") && error.contains("\"Mango\", \"variant 1\", \"2\""));
        let error = find(&[], "Mango").unwrap_err();
        assert!(error.contains("defines none"), "{error}");
    }

    #[test]
    fn a_primitive_takes_the_material_its_mapping_gives_the_variant() {
        let prim = primitive(serde_json::json!({"mappings": [
            {"material": 4, "variants": [1, 2]},
            {"material": 0, "variants": [0]}
        ]}));
        assert_eq!(material(&prim, 0), Ok(Some(0)));
        assert_eq!(material(&prim, 2), Ok(Some(4)));
        assert_eq!(material(&prim, 3), Ok(None));
        let plain: json::mesh::Primitive =
            serde_json::from_value(serde_json::json!({"attributes": {"POSITION": 0}})).unwrap();
        assert_eq!(material(&plain, 0), Ok(None));
        let bad = primitive(serde_json::json!({"mappings": [{"variants": [0]}]}));
        assert!(material(&bad, 0)
            .unwrap_err()
            .contains("mapping 0 has no material"));
    }
}
