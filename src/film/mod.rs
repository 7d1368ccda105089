//! The film on the host and in files: the accumulation state read back from the device (sums,
//! moments, AOVs, the noise estimate and adaptive mask), the checkpoint file it is saved in
//! between runs, and the merge of partial renders of disjoint sample ranges.

pub mod checkpoint;
pub mod merge;
mod state;

pub use state::{next_milestone, Aov, AovSums, FilmState, REL_EPSILON};
