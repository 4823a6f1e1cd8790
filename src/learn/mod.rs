//! Model-free learners: they reach a model only through [`crate::model::Simulator`].

pub mod ddpg;
pub mod mfq;
pub mod nn;
