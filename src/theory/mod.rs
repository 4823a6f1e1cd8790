//! The theory checked numerically: the constants of assumptions (A1)–(A3) and (B), and the checks
//! of Theorem 2 (ε') and Corollary 3 (the softmax bound), step by step (paper §3 and appendix C),
//! and the audits that let each ingredient fail ([`audit`]).

pub mod audit;
pub mod checks;
pub mod constants;
