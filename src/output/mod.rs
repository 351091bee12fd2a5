//! Outputs: the .npy surface, surface.json, heightmap PNGs, all written atomically.
pub mod pictures;
