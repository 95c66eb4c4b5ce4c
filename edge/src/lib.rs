//! The edge: what runs on the probe holder's board.
//!
//! The camera branch's algorithms (detection, PnP, the joint solve, tracking) are the
//! `sonotrack-vision` crate's; the refinement's are [`refine`]'s. The rest is the edge's rim: the
//! bus, V4L2 capture, the nodes of the live graph and their supervisor, the links' transports,
//! and recordings read and written, each an adapter around those pure functions.
//! - [`bench`]: accuracy of the camera branch on recordings with ground truth;
//! - [`bus`]: the iceoryx2 shared-memory services the frames travel on;
//! - [`capture`]: V4L2 sources (mode negotiation, buffer stamps, drops) and their device adapter;
//! - [`process`]: a recording tracked (and refined) offline in one streaming pass;
//! - [`recording`]: a tracked recording's poses as the replays send them;
//! - [`refine`]: the learned refinement of the Dual-Cam poses from the B-mode sequence (tract);
//! - [`replay`]: a recording published into the bus in place of the devices;
//! - [`jpeg`]: MJPEG to luma, decoded straight into a shared-memory sample;
//! - [`nodes`]: the processes of the live graph (tracker, fuser, links, recorder, capture) and their supervisor;
//! - [`supervisor`]: `run`, the node graph as supervised processes;
//! - [`transport`]: the protocol adapters that carry poses off the edge (OpenIGTLink server, serial
//!   pose link), which the links node ([`nodes::links`]) drives.

pub mod bench;
pub mod bus;
pub mod capture;
pub mod jpeg;
pub mod nodes;
pub mod process;
pub mod recording;
pub mod refine;
pub mod replay;
pub mod supervisor;
pub mod transport;
