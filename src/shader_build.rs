//! Assembling, validating, compiling and reflecting the WGSL kernels with naga.
//!
//! This file is compiled by `build.rs`, by the tests that check error reporting, and by the
//! library, which specialises the embedded trace kernel at run time (`kernel_variants`). WGSL has no include mechanism, so a
//! kernel names the library files it needs with `#include "lib/name.wgsl"` lines (paths relative
//! to the including file); each is pasted in once, and a line map turns every naga error
//! location back into the original file and line.

#[path = "shader_prune.rs"]
mod prune;

use std::borrow::Cow;
use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// WGSL text assembled from a kernel and its includes, with the origin of every line.
pub struct Assembled {
    pub source: String,
    /// `origins[i]` is the (file, 1-based line) that line `i + 1` of `source` came from.
    pub origins: Vec<(PathBuf, u32)>,
    /// Every file that went into `source` (for build-script change tracking).
    pub files: Vec<PathBuf>,
}

/// A WGSL struct as naga lays it out: name, size, and each member's name and offset.
pub type StructLayout = (String, u32, Vec<(String, u32)>);

/// What a kernel variable bound to a descriptor is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum BindingKind {
    /// `var<storage, read>`.
    ReadOnlyStorage,
    /// `var<storage, read_write>`.
    Storage,
    /// `texture_storage_2d<rgba32uint, read>` read with `textureLoad` (a table, src/gpu/table.rs).
    Texture,
}

/// What the host needs to know about a compiled kernel, reflected from the naga module.
pub struct Reflection {
    pub workgroup_size: [u32; 3],
    pub immediate_size: u32,
    /// (group, binding, variable name, kind)
    pub bindings: Vec<(u32, u32, String, BindingKind)>,
    /// (struct name, size, [(member name, offset)])
    pub structs: Vec<StructLayout>,
}

pub struct Compiled {
    pub spirv: Vec<u32>,
    pub reflection: Reflection,
    pub files: Vec<PathBuf>,
}

impl Compiled {
    /// The SPIR-V words as little-endian bytes, as Vulkan reads them.
    pub fn spirv_bytes(&self) -> Vec<u8> {
        self.spirv.iter().flat_map(|w| w.to_le_bytes()).collect()
    }
}

/// Pastes the `#include`d files into the kernel at `path`, each at most once.
pub fn assemble(path: &Path) -> Result<Assembled, String> {
    let mut out = Assembled {
        source: String::new(),
        origins: Vec::new(),
        files: Vec::new(),
    };
    let mut seen = HashSet::new();
    append_file(path, &mut out, &mut seen, &mut Vec::new())?;
    Ok(out)
}

fn append_file(
    path: &Path,
    out: &mut Assembled,
    seen: &mut HashSet<PathBuf>,
    stack: &mut Vec<PathBuf>,
) -> Result<(), String> {
    let canonical = path
        .canonicalize()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    if stack.contains(&canonical) {
        return Err(format!("{}: include cycle", path.display()));
    }
    if !seen.insert(canonical.clone()) {
        return Ok(());
    }
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    out.files.push(path.to_path_buf());
    stack.push(canonical);
    for (index, line) in text.lines().enumerate() {
        let line_number = index as u32 + 1;
        if let Some(rest) = line.trim_start().strip_prefix("#include") {
            let name = rest.trim().trim_matches('"');
            if name.is_empty() {
                return Err(format!(
                    "{}:{line_number}: #include needs a file name",
                    path.display()
                ));
            }
            let included = path.parent().unwrap_or(Path::new(".")).join(name);
            if !included.is_file() {
                return Err(format!(
                    "{}:{line_number}: cannot include {}: no such file",
                    path.display(),
                    included.display()
                ));
            }
            append_file(&included, out, seen, stack)?;
        } else {
            out.source.push_str(line);
            out.source.push('\n');
            out.origins.push((path.to_path_buf(), line_number));
        }
    }
    stack.pop();
    Ok(())
}

/// A WGSL `const` of scalar type, for the host's copy: its name, Rust type, value as Rust
/// source, and the file it is declared in.
pub struct ScalarConstant {
    pub name: String,
    pub rust_type: &'static str,
    pub value: String,
    pub file: PathBuf,
}

/// Every named `const` of `module` whose value is a scalar literal (u32, i32, f32, bool), in
/// declaration order. A scalar const of another type, or one declared without a type (naga
/// keeps those abstract and drops them from the module), is an error naming it, so that no
/// constant silently goes missing on the host.
pub fn scalar_constants(
    module: &naga::Module,
    assembled: &Assembled,
) -> Result<Vec<ScalarConstant>, String> {
    for (i, line) in assembled.source.lines().enumerate() {
        let Some(rest) = line.trim_start().strip_prefix("const ") else {
            continue;
        };
        let name: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        if rest[name.len()..].trim_start().starts_with('=') {
            return Err(format!(
                "{}: const {name} has no type; give it one (u32, i32, f32 or bool) so the \
                 host's copy in shader_constants.rs is generated",
                assembled.locate(i as u32 + 1, 1)
            ));
        }
    }
    let mut out = Vec::new();
    for (handle, constant) in module.constants.iter() {
        let Some(name) = &constant.name else { continue };
        let naga::Expression::Literal(literal) = module.global_expressions[constant.init] else {
            continue;
        };
        let (rust_type, value) = match literal {
            naga::Literal::U32(v) => ("u32", v.to_string()),
            naga::Literal::I32(v) => ("i32", v.to_string()),
            // `{:?}` keeps a decimal point and round-trips the bits.
            naga::Literal::F32(v) => ("f32", format!("{v:?}")),
            naga::Literal::Bool(v) => ("bool", v.to_string()),
            other => {
                return Err(format!(
                    "const {name} is {other:?}: the host mirrors u32, i32, f32 and bool only"
                ))
            }
        };
        let line = module
            .constants
            .get_span(handle)
            .location(&assembled.source)
            .line_number;
        let file = assembled
            .origins
            .get(line.saturating_sub(1) as usize)
            .map_or_else(PathBuf::new, |(file, _)| file.clone());
        out.push(ScalarConstant {
            name: name.clone(),
            rust_type,
            value,
            file,
        });
    }
    Ok(out)
}

impl Assembled {
    /// "file:line:column" for a byte offset into `source`.
    fn locate(&self, line_number: u32, column: u32) -> String {
        match self.origins.get(line_number.saturating_sub(1) as usize) {
            Some((file, line)) => format!("{}:{line}:{column}", file.display()),
            None => format!("<assembled>:{line_number}:{column}"),
        }
    }

    fn locate_span(&self, span: naga::Span) -> String {
        let location = span.location(&self.source);
        self.locate(location.line_number, location.line_position)
    }
}

/// Assembles, parses, validates and compiles the kernel at `path` to SPIR-V 1.3, its
/// `override` constants at their defaults. Errors name the original WGSL file and line.
// The shader error tests call this; the build takes the steps one by one, to reuse the module.
#[allow(dead_code)]
pub fn compile(path: &Path) -> Result<Compiled, String> {
    let assembled = assemble(path)?;
    let (module, info) = parse(&assembled, path)?;
    let mut compiled = specialise(&module, &info, path, &[])?;
    compiled.files = assembled.files;
    Ok(compiled)
}

/// Parses and validates assembled WGSL. Errors name the original file and line (`label`
/// where the source has no line map).
pub fn parse(
    assembled: &Assembled,
    label: &Path,
) -> Result<(naga::Module, naga::valid::ModuleInfo), String> {
    let module = naga::front::wgsl::parse_str(&assembled.source).map_err(|e| {
        let at = match e.location(&assembled.source) {
            Some(l) => assembled.locate(l.line_number, l.line_position),
            None => label.display().to_string(),
        };
        let mut message = format!("{at}: error: {}", e.message());
        for (span, label) in e.labels() {
            if !label.is_empty() {
                let _ = write!(message, "\n  {}: {label}", assembled.locate_span(span));
            }
        }
        message
    })?;
    let info = validator().validate(&module).map_err(|e| {
        let at = match e.spans().next() {
            Some((span, _)) => assembled.locate_span(*span),
            None => label.display().to_string(),
        };
        let mut message = format!("{at}: validation error: {}", e.as_inner());
        let mut source: Option<&dyn std::error::Error> = std::error::Error::source(e.as_inner());
        while let Some(cause) = source {
            let _ = write!(message, ": {cause}");
            source = cause.source();
        }
        for (span, label) in e.spans() {
            if !label.is_empty() {
                let _ = write!(message, "\n  {}: {label}", assembled.locate_span(*span));
            }
        }
        message
    })?;
    Ok((module, info))
}

/// Sets the `override` constants of a validated module and writes it as SPIR-V 1.3, with its
/// reflection (`files` is left empty). The library calls this at run time for the trace
/// kernel's specialised variants.
pub fn specialise(
    module: &naga::Module,
    info: &naga::valid::ModuleInfo,
    label: &Path,
    overrides: &[(&str, f64)],
) -> Result<Compiled, String> {
    let (module, info) = with_overrides(module, info, label, overrides)?;
    let (module, info) = (module.as_ref(), info.as_ref());
    let reflection = reflect(module, label)?;
    let options = naga::back::spv::Options {
        lang_version: (1, 3),
        flags: naga::back::spv::WriterFlags::LABEL_VARYINGS,
        ..Default::default()
    };
    let entry = &module.entry_points[0];
    let pipeline = naga::back::spv::PipelineOptions {
        shader_stage: entry.stage,
        entry_point: entry.name.clone(),
    };
    // naga's writer has internal assertions that some valid modules trip: report them as an
    // error of this kernel rather than a bare panic.
    let written = std::panic::catch_unwind(|| {
        naga::back::spv::write_vec(module, info, &options, Some(&pipeline))
    })
    .map_err(|_| {
        format!(
            "{}: naga failed writing SPIR-V (an internal error; see the panic above)",
            label.display()
        )
    })?;
    let spirv = written.map_err(|e| format!("{}: SPIR-V output: {e}", label.display()))?;
    Ok(Compiled {
        spirv,
        reflection,
        files: Vec::new(),
    })
}

/// The module with `overrides` set and, when there are any, pruned of the code they turn
/// off (shader_prune.rs), validated again.
fn with_overrides<'a>(
    module: &'a naga::Module,
    info: &'a naga::valid::ModuleInfo,
    label: &Path,
    overrides: &[(&str, f64)],
) -> Result<(Cow<'a, naga::Module>, Cow<'a, naga::valid::ModuleInfo>), String> {
    let mut constants = naga::back::PipelineConstants::default();
    for (name, value) in overrides {
        constants.insert((*name).to_string(), *value);
    }
    let entry_point = module
        .entry_points
        .first()
        .map(|e| (e.stage, e.name.as_str()));
    let (module, info) =
        naga::back::pipeline_constants::process_overrides(module, info, entry_point, &constants)
            .map_err(|e| format!("{}: override constants: {e}", label.display()))?;
    if overrides.is_empty() {
        return Ok((module, info));
    }
    let mut module = module.into_owned();
    prune::prune(&mut module);
    let info = validator().validate(&module).map_err(|e| {
        format!(
            "{}: the kernel without its disabled features fails validation (an internal error): {}",
            label.display(),
            e.as_inner()
        )
    })?;
    Ok((Cow::Owned(module), Cow::Owned(info)))
}

/// The validator every kernel passes: all checks, with immediates (push constants).
fn validator() -> naga::valid::Validator {
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::IMMEDIATES,
    )
}

fn reflect(module: &naga::Module, path: &Path) -> Result<Reflection, String> {
    let [entry] = module.entry_points.as_slice() else {
        return Err(format!(
            "{}: a kernel file must have exactly one entry point, found {}",
            path.display(),
            module.entry_points.len()
        ));
    };
    if entry.stage != naga::ShaderStage::Compute || entry.name != "main" {
        return Err(format!(
            "{}: the entry point must be `@compute fn main`",
            path.display()
        ));
    }
    let mut layouter = naga::proc::Layouter::default();
    layouter
        .update(module.to_ctx())
        .map_err(|e| format!("{}: layout: {e}", path.display()))?;
    let mut reflection = Reflection {
        workgroup_size: entry.workgroup_size,
        immediate_size: 0,
        bindings: Vec::new(),
        structs: Vec::new(),
    };
    for (_, var) in module.global_variables.iter() {
        let name = var.name.clone().unwrap_or_default();
        match var.space {
            naga::AddressSpace::Immediate => {
                reflection.immediate_size = layouter[var.ty].size;
            }
            naga::AddressSpace::Storage { access } => {
                let Some(binding) = &var.binding else {
                    return Err(format!("{}: `{name}` has no binding", path.display()));
                };
                let kind = if access.contains(naga::StorageAccess::STORE) {
                    BindingKind::Storage
                } else {
                    BindingKind::ReadOnlyStorage
                };
                reflection
                    .bindings
                    .push((binding.group, binding.binding, name, kind));
            }
            naga::AddressSpace::Handle => {
                let is_table = matches!(
                    module.types[var.ty].inner,
                    naga::TypeInner::Image {
                        dim: naga::ImageDimension::D2,
                        arrayed: true,
                        class: naga::ImageClass::Storage {
                            format: naga::StorageFormat::Rgba32Uint,
                            access: naga::StorageAccess::LOAD,
                        },
                    }
                );
                let (Some(binding), true) = (&var.binding, is_table) else {
                    return Err(format!(
                        "{}: `{name}`: the only handles supported are bound `texture_storage_2d_array<rgba32uint, read>`s",
                        path.display()
                    ));
                };
                reflection.bindings.push((
                    binding.group,
                    binding.binding,
                    name,
                    BindingKind::Texture,
                ));
            }
            naga::AddressSpace::Uniform => {
                return Err(format!(
                    "{}: `{name}`: only storage buffers, textures and immediates are supported",
                    path.display()
                ));
            }
            _ => {}
        }
    }
    reflection.bindings.sort();
    for (handle, ty) in module.types.iter() {
        if let (Some(name), naga::TypeInner::Struct { members, .. }) = (&ty.name, &ty.inner) {
            let members = members
                .iter()
                .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                .collect();
            reflection
                .structs
                .push((name.clone(), layouter[handle].size, members));
        }
    }
    Ok(reflection)
}
