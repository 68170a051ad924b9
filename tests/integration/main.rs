//! Integration tests: one binary, since each links libopenvdb.

mod common;
mod edges;
mod errors;
mod fuzz;
mod grid;
mod hostile;
mod hybrid;
mod mesh_out;
mod models;
mod msrv;
mod pathing;
mod progress;
mod removal;
mod section;
mod sharp;
mod sign;
mod sign_props;
mod slicing;
mod validity;
mod vdbcheck;
