//! The compute kernels, compiled from shaders/ to SPIR-V by build.rs and embedded here with the
//! interface naga reflected from them: bindings, workgroup size, immediate (push constant) size
//! and the layout of every named struct (which tests compare with the Rust mirrors).

pub use crate::shader_build::BindingKind;

/// A storage buffer or texture the kernel declares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Binding {
    pub group: u32,
    pub binding: u32,
    pub name: &'static str,
    pub kind: BindingKind,
}

/// Size and member offsets of a WGSL struct, as naga lays it out.
#[derive(Debug, Clone, Copy)]
pub struct StructLayout {
    pub name: &'static str,
    pub size: u32,
    pub members: &'static [(&'static str, u32)],
}

/// One compiled kernel (entry point `main`).
#[derive(Debug)]
pub struct Kernel {
    pub name: &'static str,
    pub spirv: &'static [u8],
    pub workgroup_size: [u32; 3],
    pub immediate_size: u32,
    pub bindings: &'static [Binding],
    pub structs: &'static [StructLayout],
}

impl Kernel {
    /// The binding slot of the variable called `name`.
    pub fn binding(&self, name: &str) -> Option<&Binding> {
        self.bindings.iter().find(|b| b.name == name)
    }

    pub fn struct_layout(&self, name: &str) -> Option<&StructLayout> {
        self.structs.iter().find(|s| s.name == name)
    }
}

include!(concat!(env!("OUT_DIR"), "/kernels.rs"));
