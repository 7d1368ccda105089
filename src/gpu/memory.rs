//! Device memory accounting: how much a render may allocate (the driver's budget from
//! `VK_EXT_memory_budget`, else the largest device-local heap, capped by the user's
//! `BOUNCE_DEVICE_MEMORY_LIMIT`), and the running total every buffer allocation is checked
//! against, so running out is a clear error naming the sizes instead of a driver failure.

use std::sync::atomic::{AtomicU64, Ordering};

use ash::vk;

use super::GpuError;
use crate::bytes::{format_bytes, parse_bytes};

/// Caps the device memory bounce allocates (bytes, or with a K/M/G/T suffix in powers of
/// 1024): for sharing a device with other work, and for testing what running out does.
pub const MEMORY_LIMIT_VAR: &str = "BOUNCE_DEVICE_MEMORY_LIMIT";

/// How much device memory bounce may use, and where that figure comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MemoryBudget {
    pub bytes: u64,
    /// Shown in errors: "available (VK_EXT_memory_budget)", "in its largest heap", …
    pub source: String,
}

impl MemoryBudget {
    /// The budget of the device-local heap with the most room. `budgets` holds the driver's
    /// (budget, usage) per heap where it reports them (`VK_EXT_memory_budget`).
    pub fn from_heaps(heaps: &[vk::MemoryHeap], budgets: Option<&[(u64, u64)]>) -> MemoryBudget {
        let local = |i: &usize| heaps[*i].flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL);
        let indices: Vec<usize> = (0..heaps.len()).filter(local).collect();
        // A device without a device-local heap (none is known) would use any heap.
        let indices = if indices.is_empty() {
            (0..heaps.len()).collect()
        } else {
            indices
        };
        match budgets {
            Some(budgets) => MemoryBudget {
                bytes: indices
                    .iter()
                    .map(|&i| budgets[i].0.saturating_sub(budgets[i].1))
                    .max()
                    .unwrap_or(0),
                source: "available (VK_EXT_memory_budget)".into(),
            },
            None => MemoryBudget {
                bytes: indices.iter().map(|&i| heaps[i].size).max().unwrap_or(0),
                source: "in its largest device-local heap".into(),
            },
        }
    }

    /// The budget lowered to the cap in `BOUNCE_DEVICE_MEMORY_LIMIT`, when one is set.
    pub fn capped_by_env(self) -> Result<MemoryBudget, GpuError> {
        let Ok(text) = std::env::var(MEMORY_LIMIT_VAR) else {
            return Ok(self);
        };
        let cap = parse_bytes(&text)
            .map_err(|e| GpuError::Allocation(format!("{MEMORY_LIMIT_VAR}={text:?}: {e}")))?;
        Ok(if cap < self.bytes {
            MemoryBudget {
                bytes: cap,
                source: format!("allowed by {MEMORY_LIMIT_VAR}"),
            }
        } else {
            self
        })
    }
}

/// The memory a device's buffers hold, checked against its budget on every allocation.
pub(crate) struct MemoryAccount {
    budget: MemoryBudget,
    device: String,
    in_use: AtomicU64,
}

impl MemoryAccount {
    pub fn new(budget: MemoryBudget, device: &str) -> MemoryAccount {
        MemoryAccount {
            budget,
            device: device.to_string(),
            in_use: AtomicU64::new(0),
        }
    }

    /// Refuses `size` more bytes for `what` if, with `in_use`, they would exceed the budget.
    fn check(&self, what: &str, size: u64, in_use: u64) -> Result<u64, GpuError> {
        let total = in_use.saturating_add(size);
        if total > self.budget.bytes {
            return Err(self.out_of_memory(what, size, in_use));
        }
        Ok(total)
    }

    /// Whether `size` more bytes for `what` would fit now, without counting them.
    pub fn fits(&self, what: &str, size: u64) -> Result<(), GpuError> {
        self.check(what, size, self.in_use()).map(|_| ())
    }

    /// Counts `size` bytes for `what`, or refuses them if they would exceed the budget.
    pub fn reserve(&self, what: &str, size: u64) -> Result<(), GpuError> {
        let mut in_use = self.in_use.load(Ordering::Relaxed);
        loop {
            let total = self.check(what, size, in_use)?;
            match self.in_use.compare_exchange_weak(
                in_use,
                total,
                Ordering::Relaxed,
                Ordering::Relaxed,
            ) {
                Ok(_) => return Ok(()),
                Err(now) => in_use = now,
            }
        }
    }

    pub fn release(&self, size: u64) {
        self.in_use.fetch_sub(size, Ordering::Relaxed);
    }

    /// The error for `size` more bytes that do not fit (also when the driver itself fails an
    /// allocation the budget allowed).
    pub fn out_of_memory(&self, what: &str, size: u64, in_use: u64) -> GpuError {
        GpuError::OutOfMemory {
            what: what.to_string(),
            size,
            in_use,
            available: self.budget.bytes,
            device: self.device.clone(),
            limit_source: self.budget.source.clone(),
        }
    }

    pub fn in_use(&self) -> u64 {
        self.in_use.load(Ordering::Relaxed)
    }
}

/// "not enough device memory for the film: it needs 64.00 MiB (32.00 MiB more than the
/// 32.00 MiB in use), but llvmpipe has 48.00 MiB allowed by BOUNCE_DEVICE_MEMORY_LIMIT".
pub(crate) fn out_of_memory_message(
    what: &str,
    size: u64,
    in_use: u64,
    available: u64,
    device: &str,
    source: &str,
) -> String {
    let needed = if in_use == 0 {
        format_bytes(size)
    } else {
        format!(
            "{} ({} more than the {} in use)",
            format_bytes(in_use.saturating_add(size)),
            format_bytes(size),
            format_bytes(in_use)
        )
    };
    format!(
        "not enough device memory for {what}: it needs {needed}, but {device} has {} {source}; \
         render fewer pixels or a smaller scene, or use a device with more memory",
        format_bytes(available)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_budget_is_the_roomiest_device_local_heap() {
        let heap = |size, local: bool| vk::MemoryHeap {
            size,
            flags: if local {
                vk::MemoryHeapFlags::DEVICE_LOCAL
            } else {
                vk::MemoryHeapFlags::empty()
            },
        };
        let heaps = [
            heap(8 << 30, true),
            heap(64 << 30, false),
            heap(256 << 20, true),
        ];
        assert_eq!(MemoryBudget::from_heaps(&heaps, None).bytes, 8 << 30);
        // With the driver's figures, what is left of each heap's budget counts.
        let budgets = [(6 << 30, 5 << 30), (60 << 30, 0), (200 << 20, 0)];
        assert_eq!(
            MemoryBudget::from_heaps(&heaps, Some(&budgets)).bytes,
            1 << 30
        );
    }

    #[test]
    fn an_allocation_beyond_the_budget_is_refused_with_the_sizes() {
        let account = MemoryAccount::new(
            MemoryBudget {
                bytes: 1000,
                source: "in its largest device-local heap".into(),
            },
            "test device",
        );
        account.reserve("film", 600).unwrap();
        let error = account.reserve("moments", 600).unwrap_err().to_string();
        assert_eq!(
            error,
            "not enough device memory for moments: it needs 1.17 KiB (600 bytes more than the \
             600 bytes in use), but test device has 1000 bytes in its largest device-local \
             heap; render fewer pixels or a smaller scene, or use a device with more memory"
        );
        account.release(600);
        account.reserve("moments", 600).unwrap();
        assert_eq!(account.in_use(), 600);
    }
}
