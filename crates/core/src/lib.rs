//! closeranks-core: rigidity of formations (bar-and-joint frameworks) and closing ranks
//! after vehicle loss. Pure Rust, no Python: the `closeranks-python` crate binds it.
//!
//! Vertices are `u32` slots; removed vertices leave dead slots.

pub mod bordered;
pub mod closing;
pub mod components;
pub mod connectivity;
pub mod dissection;
pub mod elimination;
pub mod error;
pub mod factors;
pub mod field;
pub mod framework;
pub mod generic;
pub mod graph;
pub mod henneberg;
pub mod instance;
pub mod interrupt;
pub mod memory;
pub mod motions;
pub mod operations;
pub mod order;
pub mod pebble;
mod pebbling;
pub mod redundancy;
pub mod robustness;
pub mod stress;
pub mod triangular;

pub use error::{CoreError, Result};
pub use graph::{edge_key, Graph};
pub use interrupt::Interrupt;
