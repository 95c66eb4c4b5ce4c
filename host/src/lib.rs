//! The host: where tracked frames become volumes.
//!
//! - [`metaimage`]: MetaImage and NRRD files (PLUS sequences and volumes, 3D Slicer's `.mha`), and the
//!   coordinate convention of every file we write (`ReferenceSpace`: a session's board is Slicer's RAS);
//! - [`plus`]: PLUS's tracked sequences and device-set configuration;
//! - [`splat`]: the pixel loops (nearest, trilinear) that carry a frame into voxels, for both volumes;
//! - [`compound`]: forward compounding into a grid, normalisation, hole filling (pure);
//! - [`session`]: a sonotrack session's US frames with the edge's or the true poses;
//! - [`surface`]: isosurfaces (STL, PLY) and the paper's reconstruction metrics;
//! - [`live`]: a volume that grows as frames arrive (bricks made on demand);
//! - [`bedside`], [`web`], [`live_view`]: the bedside view of `live --web` (its messages, its web
//!   server, and the two joined to the live volume), [`sequence_writer`] for its Record button;
//! - [`evaluate`]: a tracked session against its ground truth, the paper's metrics;
//! - [`report`]: `eval`'s HTML page and figures;
//! - [`reconstruct`]: a PLUS sequence and configuration through the compounding, as PLUS does it.

pub mod bedside;
pub mod compound;
pub mod evaluate;
pub mod float;
pub mod live;
pub mod live_view;
pub mod metaimage;
pub mod plus;
pub mod reconstruct;
pub mod report;
pub mod sequence_writer;
pub mod session;
pub mod splat;
pub mod surface;
pub mod web;
