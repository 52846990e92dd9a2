//! mjil's one integration test binary (as ripgrep has one): each module tests one part.
mod alloc;
mod common;
mod env_facts;
mod env_parity;
mod experts;
mod figures;
mod hostile;
mod hw1;
mod lab;
mod models;
mod nn;
mod numpy_blas;
mod report;
mod rng;
mod stops;
mod sweep;
mod video;
