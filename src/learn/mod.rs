//! Model-free learners: they reach a model only through [`crate::model::Simulator`].

pub mod mfq;
pub mod nn;
