//! What runs leave on disk and on screen: the HDF5 output file, the XDMF file
//! beside it for ParaView, the aerodynamics-only file, runs into files, plots, and
//! time histories read back for analysis, and the stability analysis' file.
pub mod aero_file;
pub mod channels;
#[cfg(feature = "plot")]
pub mod envelope_plot;
pub mod partial;
#[cfg(feature = "plot")]
pub mod plot;
pub mod runfile;
pub mod stability_file;
pub mod writer;
pub mod xdmf;
