//! Space: the periodic cell and the neighbor search over it.

pub mod brute_force;
pub mod cell;
pub mod neighbors;
pub mod order;

pub use cell::Cell;
pub use neighbors::{NeighborList, Pair};
