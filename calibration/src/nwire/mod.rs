//! Probe calibration with an N-wire phantom, the way PLUS's fCal does it: the phantom's
//! definition ([`phantom`]), its wire crossings found in each B-mode frame ([`segment`]), and the
//! image-to-probe transform solved from them and the frames' tracked poses ([`calibrate`]).

pub mod calibrate;
pub mod phantom;
pub mod segment;
