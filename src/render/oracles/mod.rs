//! What the GPU is held to: the f64 CPU marcher over the same stored values
//! ([`reference`]), the phantoms' analytic fields ray cast in f64
//! ([`analytic`]), and image comparisons ([`metrics`]).

pub mod analytic;
pub mod cells;
pub mod metrics;
pub mod reference;
