//! Tests of `scene::load` on small generated files and on the shared glTF corpora.

mod animation;
mod attributes;
mod bounds;
mod compressed;
mod corpus;
mod errors;
mod fixture;
mod geometry;
mod lights;
mod meshopt;
