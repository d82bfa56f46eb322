//! Scenes, ray-cast depth, ray-traced ground-truth obscurance, image metrics and depth-file
//! formats for `sao`.
#![warn(missing_docs)]

pub mod formats;
