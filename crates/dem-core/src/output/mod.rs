//! Trajectory output. [`H5mdWriter`]: H5MD 1.1 in HDF5, frame by frame, flushed after each frame,
//! with an XDMF index beside it for ParaView ([`xdmf`]). [`McapWriter`]: MCAP for Foxglove.

mod hdf5;
pub mod mcap;
pub mod povray;
pub mod xdmf;

pub use self::hdf5::{read_frame, Frame, H5mdWriter, OutputError};
pub use self::mcap::{ColorBy, McapWriter};
