//! Links from the edge to whatever consumes its poses: adapters at the rim, around the pure wire
//! codecs in `sonotrack_shared`.

pub mod igtl;
pub mod serial;
