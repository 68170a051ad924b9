//! Integration tests: one binary, since each links libopenvdb.

mod common;
mod errors;
mod fuzz;
mod grid;
mod hostile;
mod hybrid;
mod models;
mod msrv;
mod pathing;
mod section;
mod slicing;
mod validity;
mod vdbcheck;
