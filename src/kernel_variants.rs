//! Trace kernels specialised to a [`FeatureSet`], compiled from the embedded WGSL at run time
//! and kept for the life of the process.
//!
//! Why at run time: with 20 features there are 2^20 kernels, far too many to compile in the
//! build; a scene needs one. naga parses and validates the assembled trace kernel once per
//! process (tens of milliseconds in a release build), then sets the feature constants and
//! writes SPIR-V for each key asked for (a few milliseconds). The driver's compile of that
//! SPIR-V is what costs, and the persistent pipeline cache (`gpu::PipelineCache`) and the
//! driver's own shader cache serve it on later runs.
//!
//! Each variant is leaked into a `&'static Kernel`, as the build's kernels are: the cache is
//! bounded by the keys a process renders with (a handful), and a kernel lives as long as the
//! pipelines made from it may.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{Mutex, OnceLock};

use crate::kernel_features::FeatureSet;
use crate::kernels::{Binding, Kernel, StructLayout, TRACE};
use crate::shader_build;

/// The trace kernel with its includes pasted in, as build.rs assembled and validated it.
const TRACE_SOURCE: &str = include_str!(concat!(env!("OUT_DIR"), "/trace.assembled.wgsl"));

/// A kernel that can be specialised: the build's kernel with every feature, and the source it
/// was compiled from (with its includes pasted in).
#[derive(Clone, Copy)]
pub struct Specialisable {
    pub full: &'static Kernel,
    pub source: &'static str,
}

/// The trace kernel.
pub const TRACE_KERNEL: Specialisable = Specialisable {
    full: &TRACE,
    source: TRACE_SOURCE,
};

type Parsed = (naga::Module, naga::valid::ModuleInfo);

/// `kernel`'s source parsed and validated, once per process.
fn parsed(kernel: Specialisable) -> Result<&'static Parsed, String> {
    type Cache = Mutex<BTreeMap<&'static str, &'static Result<Parsed, String>>>;
    static PARSED: OnceLock<Cache> = OnceLock::new();
    let cache = PARSED.get_or_init(Default::default);
    let lookup = || {
        // A panic elsewhere while the lock was held leaves the map as valid as before.
        let mut map = cache.lock().unwrap_or_else(|e| e.into_inner());
        *map.entry(kernel.full.name).or_insert_with(|| {
            let assembled = shader_build::Assembled {
                source: kernel.source.to_string(),
                origins: Vec::new(),
                files: Vec::new(),
            };
            let path = format!("{}.wgsl", kernel.full.name);
            Box::leak(Box::new(shader_build::parse(&assembled, Path::new(&path))))
        })
    };
    lookup().as_ref().map_err(Clone::clone)
}

/// Starts parsing the trace kernel on another thread, so that a command which will render
/// finds it parsed by the time it knows the scene's features (the parse takes tens of
/// milliseconds; scene loading and device creation run meanwhile).
pub fn parse_in_background() {
    // A parse error is reported by the `trace_kernel` call that needs the module.
    std::thread::spawn(|| {
        let _ = parsed(TRACE_KERNEL);
    });
}

/// The trace kernel compiled with exactly `features`.
pub fn trace_kernel(features: FeatureSet) -> Result<&'static Kernel, String> {
    specialised(TRACE_KERNEL, features)
}

/// `kernel` compiled with exactly `features`: the build's full kernel for every feature, else
/// a variant compiled now or earlier in this process.
pub fn specialised(kernel: Specialisable, features: FeatureSet) -> Result<&'static Kernel, String> {
    if features == FeatureSet::all() {
        return Ok(kernel.full);
    }
    type Variants = Mutex<BTreeMap<(&'static str, FeatureSet), &'static Kernel>>;
    static VARIANTS: Variants = Mutex::new(BTreeMap::new());
    let key = (kernel.full.name, features);
    // Not held while compiling (milliseconds): other threads may look up variants meanwhile.
    if let Some(variant) = VARIANTS.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
        return Ok(variant);
    }
    let variant = compile(kernel, features)?;
    let mut variants = VARIANTS.lock().unwrap_or_else(|e| e.into_inner());
    Ok(*variants.entry(key).or_insert(variant))
}

/// A short name of the variant for messages and debug names: the kernel's name and the
/// features it lacks, e.g. `trace-no-textures-no-sheen`.
pub fn variant_name(kernel: &str, features: FeatureSet) -> String {
    let mut name = String::from(kernel);
    for feature in crate::kernel_features::ALL {
        if !features.contains(*feature) {
            name.push_str("-no-");
            name.push_str(feature.name);
        }
    }
    name
}

fn compile(kernel: Specialisable, features: FeatureSet) -> Result<&'static Kernel, String> {
    let (module, info) = parsed(kernel)?;
    let full = kernel.full;
    let overrides: Vec<(&str, f64)> = features.overrides().collect();
    let name = variant_name(full.name, features);
    let compiled = shader_build::specialise(module, info, Path::new(&name), &overrides)?;
    let r = &compiled.reflection;
    // The variant's interface is the full kernel's, less bindings it no longer reads.
    if r.workgroup_size != full.workgroup_size || r.immediate_size != full.immediate_size {
        return Err(format!(
            "{name}: workgroup size or immediates differ from the full {} kernel's",
            full.name
        ));
    }
    let bindings: Vec<Binding> = r
        .bindings
        .iter()
        .map(|(group, binding, var, kind)| {
            full.bindings
                .iter()
                .find(|b| b.name == var)
                .filter(|b| b.group == *group && b.binding == *binding && b.kind == *kind)
                .copied()
                .ok_or_else(|| format!("{name}: binding `{var}` differs from the full kernel's"))
        })
        .collect::<Result<_, _>>()?;
    let structs: Vec<StructLayout> = r
        .structs
        .iter()
        .map(|(struct_name, size, members)| {
            full.struct_layout(struct_name)
                .filter(|full| {
                    full.size == *size
                        && full.members.len() == members.len()
                        && full
                            .members
                            .iter()
                            .zip(members)
                            .all(|((a, x), (b, y))| a == b && x == y)
                })
                .copied()
                .ok_or_else(|| {
                    format!("{name}: struct `{struct_name}` differs from the full kernel's")
                })
        })
        .collect::<Result<_, _>>()?;
    let bytes = compiled.spirv_bytes();
    Ok(Box::leak(Box::new(Kernel {
        name: Box::leak(name.into_boxed_str()),
        spirv: Box::leak(bytes.into_boxed_slice()),
        workgroup_size: full.workgroup_size,
        immediate_size: full.immediate_size,
        bindings: Box::leak(bindings.into_boxed_slice()),
        structs: Box::leak(structs.into_boxed_slice()),
    })))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel_features::ALL;

    /// Every feature's gates are in a form shader_prune.rs sees: leaving any one feature out
    /// makes the kernel smaller than the one with everything. (A gate it cannot see still
    /// renders right, since the driver removes the code too, but start-up pays for it.)
    #[test]
    fn each_feature_left_out_shrinks_the_kernel() {
        let everything = compile(TRACE_KERNEL, FeatureSet::all())
            .unwrap()
            .spirv
            .len();
        assert!(everything <= TRACE.spirv.len());
        for feature in ALL {
            let without = FeatureSet(FeatureSet::all().0 & !(1 << feature.bit));
            let size = compile(TRACE_KERNEL, without).unwrap().spirv.len();
            println!("without {}: {size} of {everything} bytes", feature.name);
            assert!(
                size < everything,
                "{}: {size} of {everything} bytes",
                feature.name
            );
        }
        let lambertian = compile(TRACE_KERNEL, FeatureSet::EMPTY)
            .unwrap()
            .spirv
            .len();
        println!("without every feature: {lambertian} of {everything} bytes");
        assert!(
            lambertian < everything / 2,
            "{lambertian} of {everything} bytes"
        );
    }
}
