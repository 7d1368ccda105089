//! Faults the tests inject, compiled only with the `fault-injection` feature (which the
//! test builds turn on and release builds never have): `BOUNCE_FAULT_LOSE_DEVICE_AT=N`
//! makes the N-th trace-kernel submission of the process (1-based) fail with
//! VK_ERROR_DEVICE_LOST, as a GPU watchdog or a driver reset would, and the device stays
//! lost from then on.

use std::sync::atomic::{AtomicU64, Ordering};

/// Names the kernel submission that fails.
pub const LOSE_DEVICE_VAR: &str = "BOUNCE_FAULT_LOSE_DEVICE_AT";

static KERNEL_SUBMISSIONS: AtomicU64 = AtomicU64::new(0);

/// Counts one trace-kernel submission; true when the environment asks for this one to fail.
pub fn lose_device_now() -> bool {
    let n = KERNEL_SUBMISSIONS.fetch_add(1, Ordering::SeqCst) + 1;
    std::env::var(LOSE_DEVICE_VAR)
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
        == Some(n)
}
