//! Trajectory output. [`H5mdWriter`]: H5MD 1.1 in HDF5, frame by frame, flushed after each frame.

mod hdf5;

pub use self::hdf5::{H5mdWriter, OutputError};
