//! How much host memory a scene may make the loader allocate: a multiple of its input (the
//! glTF or GLB file, its buffers and its image files), with a floor. A few kilobytes of JSON
//! can otherwise ask for gigabytes: many images sharing one small PNG that decodes to 64 MiB,
//! a mesh instanced thousands of times, accessors of zeros without a buffer view. The real
//! sample models need at most about 40x their input; bombs need thousands.

use std::cell::Cell;

use crate::bytes::format_bytes;

/// Allocations up to this many times the input are allowed...
pub(crate) const INPUT_RATIO: u64 = 256;
/// ...and at least this much, whatever the input.
pub(crate) const FLOOR_BYTES: u64 = 256 << 20;

/// Bytes the loader has committed to, against the scene's allowance. Shared by reference
/// between the readers that allocate (hence the `Cell`).
pub(crate) struct HostBudget {
    input: u64,
    limit: u64,
    used: Cell<u64>,
}

impl HostBudget {
    pub fn for_input(input: u64) -> HostBudget {
        HostBudget {
            input,
            limit: input.saturating_mul(INPUT_RATIO).max(FLOOR_BYTES),
            used: Cell::new(0),
        }
    }

    /// Counts `bytes` that are about to be allocated, or says why they are not allowed
    /// ("would bring the scene to …", for the caller to put after what they are for).
    pub fn charge(&self, bytes: u64) -> Result<(), String> {
        let total = self.used.get().saturating_add(bytes);
        if total > self.limit {
            return Err(format!(
                "would bring the scene to {} of memory, more than the {} bounce allows \
                 for {} of input ({INPUT_RATIO}x its size, at least {})",
                format_bytes(total),
                format_bytes(self.limit),
                format_bytes(self.input),
                format_bytes(FLOOR_BYTES)
            ));
        }
        self.used.set(total);
        Ok(())
    }

    /// Bytes still allowed (a ceiling for decoders that allocate before they can be charged).
    pub fn remaining(&self) -> u64 {
        self.limit.saturating_sub(self.used.get())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_allowance_is_a_multiple_of_the_input_with_a_floor() {
        let small = HostBudget::for_input(1000);
        small.charge(FLOOR_BYTES - 10).unwrap();
        let error = small.charge(11).unwrap_err();
        assert!(
            error.starts_with(
                "would bring the scene to 256.00 MiB of memory, more than the 256.00 MiB"
            ),
            "{error}"
        );
        assert!(
            error.contains("for 1000 bytes of input (256x its size"),
            "{error}"
        );
        // A refused charge is not counted.
        small.charge(10).unwrap();

        let large = HostBudget::for_input(10 << 20);
        large.charge(2 << 30).unwrap();
        assert!(large.charge(1 << 30).is_err());
    }
}
