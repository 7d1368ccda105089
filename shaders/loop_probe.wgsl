//! Does the device run a long loop to its end? llvmpipe in older Mesa releases (22.3, the one
//! Debian 12 ships) stops every loop of an invocation once all its loops together have run
//! 65,535 iterations, a guard against shaders that never end. The trace kernel's invocations
//! loop over many paths (path regeneration), so on such a device it takes one path each.
//! probe[0] is the iteration count asked for; the kernel writes the count it reached to
//! probe[1].
@group(0) @binding(0) var<storage, read_write> probe: array<u32, 2>;

@compute @workgroup_size(1, 1, 1)
fn main() {
    let wanted = probe[0];
    var reached = 0u;
    loop {
        if reached >= wanted {
            break;
        }
        reached += 1u;
    }
    probe[1] = reached;
}
