//! Integration tests of the osim crate.
mod arm26;
mod coupled;
mod hostile;
mod static_opt;
