//! Building the DAG of stages for one or more experiments.

use crate::stage::Stage;

/// Index of a stage in a [`PlanBuilder`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(pub usize);

/// A stage in the plan with the upstream stages it reads, each bound to a role name that the
/// stage uses with `StageContext::input(role)`.
pub struct Node {
    /// A human-readable label (`"cornell_box/render"`), for logs and the report.
    pub label: String,
    /// The work itself.
    pub stage: Box<dyn Stage>,
    /// `(role, upstream node)` pairs.
    pub deps: Vec<(String, NodeId)>,
}

/// Collects stages in dependency order: a node's dependencies are always added before it,
/// so the DAG cannot have a cycle.
#[derive(Default)]
pub struct PlanBuilder {
    nodes: Vec<Node>,
}

impl PlanBuilder {
    /// Adds a stage reading the outputs of `deps` (each `(role, node)`), and returns its id.
    pub fn add(&mut self, label: impl Into<String>, stage: Box<dyn Stage>, deps: Vec<(&str, NodeId)>) -> NodeId {
        let deps = deps.into_iter().map(|(role, id)| (role.to_string(), id)).collect();
        self.nodes.push(Node { label: label.into(), stage, deps });
        NodeId(self.nodes.len() - 1)
    }

    /// The nodes added so far, in the order they were added.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// Takes the nodes out.
    pub fn into_nodes(self) -> Vec<Node> {
        self.nodes
    }
}
