//! Integration tests of the core crate: analytic scenes, projections, passes, bad input.

mod common;

mod analytic;
mod bad_input;
mod context;
mod depth_precision;
mod fast_path;
mod formulas;
mod half_res;
mod holes;
mod passes;
mod properties;
mod quantisation;
mod temporal;
mod threads;
