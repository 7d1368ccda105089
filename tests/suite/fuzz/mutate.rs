//! The fuzzer's mutations (drawn from the shared seeded generator): byte-level edits (bit flips, boundary values,
//! cuts, splices, length fields) and structural edits of glTF JSON (values swapped for
//! boundary numbers or the wrong type, keys removed, indices out of range, cycles).

use serde_json::Value;

pub use bounce::harness::Rng;

/// Values at the edges of what a reader expects of a 32-bit field.
const EDGE_U32: [u32; 9] = [0, 1, 2, 3, 0x7f, 0xff, 0x7fff_ffff, 0x8000_0000, u32::MAX];

/// One to four byte-level edits of `bytes`.
pub fn bytes(rng: &mut Rng, bytes: &mut Vec<u8>) {
    for _ in 0..1 + rng.below(4) {
        if bytes.is_empty() {
            bytes.push(rng.next_u64() as u8);
            continue;
        }
        let at = rng.below(bytes.len());
        match rng.below(7) {
            0 => bytes[at] ^= 1 << rng.below(8),
            1 => bytes[at] = *rng.pick(&[0u8, 0xff, 0x7f, 0x80, b'0', b'-']),
            2 => bytes.truncate(at),
            3 => {
                // A little-endian length or offset field set to a boundary value.
                let at = at & !3;
                let value = rng.pick(&EDGE_U32).to_le_bytes();
                let end = (at + 4).min(bytes.len());
                bytes[at..end].copy_from_slice(&value[..end - at]);
            }
            4 => {
                let len = 1 + rng.below(64.min(bytes.len() - at));
                bytes.drain(at..at + len);
            }
            5 => {
                // A run of the file repeated elsewhere.
                let from = rng.below(bytes.len());
                let len = 1 + rng.below(256.min(bytes.len() - from));
                let run: Vec<u8> = bytes[from..from + len].to_vec();
                let to = rng.below(bytes.len());
                bytes.splice(to..to, run);
            }
            _ => {
                let run = vec![rng.next_u64() as u8; 1 + rng.below(32)];
                bytes.splice(at..at, run);
            }
        }
    }
}

/// Every value in `root` with its path, for picking one to edit.
fn paths(root: &Value) -> Vec<Vec<PathStep>> {
    let mut out = Vec::new();
    let mut stack = vec![(root, Vec::new())];
    while let Some((value, path)) = stack.pop() {
        match value {
            Value::Object(map) => {
                for (k, v) in map {
                    let mut p = path.clone();
                    p.push(PathStep::Key(k.clone()));
                    stack.push((v, p));
                }
            }
            Value::Array(items) => {
                for (i, v) in items.iter().enumerate() {
                    let mut p = path.clone();
                    p.push(PathStep::Index(i));
                    stack.push((v, p));
                }
            }
            _ => {}
        }
        out.push(path);
    }
    out
}

#[derive(Clone)]
enum PathStep {
    Key(String),
    Index(usize),
}

fn at<'a>(root: &'a mut Value, path: &[PathStep]) -> &'a mut Value {
    let mut v = root;
    for step in path {
        v = match step {
            PathStep::Key(k) => &mut v[k.as_str()],
            PathStep::Index(i) => &mut v[*i],
        };
    }
    v
}

/// Numbers a glTF reader must survive in counts, indices, offsets and factors.
fn edge_number(rng: &mut Rng) -> Value {
    let numbers: [Value; 11] = [
        (-1).into(),
        0.into(),
        1.into(),
        3.into(),
        255.into(),
        65536.into(),
        i64::from(i32::MAX).into(),
        4_294_967_297u64.into(),
        u64::MAX.into(),
        serde_json::json!(1e300),
        serde_json::json!(-0.5),
    ];
    rng.pick(&numbers).clone()
}

/// One to three structural edits of a glTF document.
pub fn json(rng: &mut Rng, root: &mut Value) {
    for _ in 0..1 + rng.below(3) {
        let all = paths(root);
        let path = rng.pick(&all).clone();
        let target = at(root, &path);
        match rng.below(8) {
            0 | 1 => *target = edge_number(rng),
            2 => {
                let wrong: [Value; 5] = [
                    Value::Null,
                    "MAT4".into(),
                    serde_json::json!([]),
                    serde_json::json!({}),
                    true.into(),
                ];
                *target = rng.pick(&wrong).clone();
            }
            3 => match target {
                Value::Object(map) if !map.is_empty() => {
                    let key = map.keys().nth(rng.below(map.len())).cloned();
                    map.remove(&key.unwrap_or_default());
                }
                Value::Array(items) if !items.is_empty() => {
                    items.remove(rng.below(items.len()));
                }
                _ => *target = Value::Null,
            },
            4 => {
                // An element repeated many times (large arrays, shared indices).
                // (At most about 1 MB of it: the fuzzer's own inputs stay small.)
                if let Value::Array(items) = target {
                    if let Some(first) = items.first().cloned() {
                        let size = serde_json::to_vec(&first).map_or(usize::MAX, |v| v.len());
                        let times = (*rng.pick(&[2usize, 100, 5000])).min((1 << 20) / size.max(1));
                        items.extend(std::iter::repeat_n(first, times));
                    }
                }
            }
            5 => {
                // A node that is its own child, or a child list pointing back up.
                if let Some(nodes) = root.get_mut("nodes").and_then(Value::as_array_mut) {
                    let n = nodes.len();
                    if n > 0 {
                        let (i, j) = (rng.below(n), rng.below(n));
                        if let Some(node) = nodes[i].as_object_mut() {
                            node.insert("children".into(), serde_json::json!([i, j]));
                        }
                    }
                }
            }
            6 => {
                // Accessor fields that decide how much is read and allocated.
                if let Some(accessors) = root.get_mut("accessors").and_then(Value::as_array_mut) {
                    if !accessors.is_empty() {
                        let i = rng.below(accessors.len());
                        let field =
                            *rng.pick(&["count", "byteOffset", "componentType", "bufferView"]);
                        let value = edge_number(rng);
                        if let Some(accessor) = accessors[i].as_object_mut() {
                            accessor.insert(field.into(), value);
                        }
                    }
                }
            }
            _ => {
                // Deep nesting where the document has none.
                let mut deep = Value::Null;
                for _ in 0..*rng.pick(&[64usize, 1000]) {
                    deep = serde_json::json!({ "extras": deep });
                }
                *target = deep;
            }
        }
    }
}
