//! Textures, vertex attributes and materials end to end: generated glTF scenes rendered on
//! the device, compared with independent models of what glTF says they must show.

mod albedo;
mod alpha_blend;
mod alpha_mask;
mod alpha_shadow;
mod cli;
mod emission;
mod lod;
mod many;
mod plane;
mod reference;
mod surface;
