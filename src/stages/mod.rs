//! The stage kinds: each turns a manifest section into a [`crate::stage::Stage`] and plans
//! it into the DAG.
