//! Integration tests of the osim crate.
mod arm26;
mod hostile;
mod static_opt;
