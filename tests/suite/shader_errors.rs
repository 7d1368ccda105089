//! Shader build errors name the WGSL file and line they come from, also inside an included
//! library file, and for both parse and validation errors.

#[path = "../../src/shader_build.rs"]
#[allow(dead_code)]
mod shader_build;

use std::path::Path;

fn write(dir: &Path, name: &str, text: &str) {
    let path = dir.join(name);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

const KERNEL: &str = "#include \"lib/util.wgsl\"\n\
@group(0) @binding(0) var<storage, read_write> out: array<f32>;\n\
@compute @workgroup_size(64)\n\
fn main(@builtin(global_invocation_id) id: vec3u) {\n\
    out[id.x] = twice(f32(id.x));\n\
}\n";

#[test]
fn a_good_kernel_compiles_and_reflects() {
    let dir = crate::common::temp_dir("shader-good");
    write(
        &dir,
        "lib/util.wgsl",
        "fn twice(x: f32) -> f32 {\n    return 2.0 * x;\n}\n",
    );
    write(&dir, "k.wgsl", KERNEL);
    let compiled = shader_build::compile(&dir.join("k.wgsl")).expect("compiles");
    assert_eq!(compiled.reflection.workgroup_size, [64, 1, 1]);
    assert_eq!(
        compiled.reflection.bindings,
        vec![(0, 0, "out".to_string(), shader_build::BindingKind::Storage)]
    );
    assert_eq!(compiled.spirv[0], 0x0723_0203, "SPIR-V magic");
}

#[test]
fn parse_error_in_an_included_file_names_that_file_and_line() {
    let dir = crate::common::temp_dir("shader-parse");
    // Line 3 is missing its semicolon.
    write(
        &dir,
        "lib/util.wgsl",
        "// helpers\nfn twice(x: f32) -> f32 {\n    return 2.0 * x\n}\n",
    );
    write(&dir, "k.wgsl", KERNEL);
    let error = shader_build::compile(&dir.join("k.wgsl"))
        .err()
        .expect("fails");
    let want = format!("{}:", dir.join("lib/util.wgsl").display());
    assert!(error.starts_with(&want), "{error}");
    let line: u32 = error[want.len()..]
        .split(':')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((3..=4).contains(&line), "reported line {line}: {error}");
}

#[test]
fn validation_error_names_the_kernel_file_and_line() {
    let dir = crate::common::temp_dir("shader-valid");
    write(
        &dir,
        "lib/util.wgsl",
        "fn twice(x: f32) -> f32 {\n    return 2.0 * x;\n}\n",
    );
    // Line 5 passes a u32 where twice() takes an f32.
    write(
        &dir,
        "k.wgsl",
        &KERNEL.replace("twice(f32(id.x))", "twice(id.x)"),
    );
    let error = shader_build::compile(&dir.join("k.wgsl"))
        .err()
        .expect("fails");
    let want = format!("{}:5:", dir.join("k.wgsl").display());
    assert!(error.starts_with(&want), "{error}");
}

#[test]
fn a_missing_include_is_reported_where_it_is_included() {
    let dir = crate::common::temp_dir("shader-include");
    write(&dir, "k.wgsl", KERNEL);
    let error = shader_build::compile(&dir.join("k.wgsl"))
        .err()
        .expect("fails");
    assert!(error.contains("k.wgsl:1: cannot include"), "{error}");
}
