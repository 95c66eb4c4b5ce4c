//! Transports from the edge to whatever consumes its poses (an OpenIGTLink server, the serial
//! pose link): adapters at the rim, around the pure wire codecs in `sonotrack_shared`. The links
//! node (`nodes::links`) drives them.

pub mod igtl;
pub mod serial;
