//! The plan: stages, their dependencies and their keys; and the executor that runs them.

mod plan;

pub use plan::{Node, NodeId, PlanBuilder};
