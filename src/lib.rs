//! anacomp: a virtual 1960 electronic analogue computer.
//!
//! The crate is layered; each folder may use only those listed before it
//! (ARCHITECTURE.md gives the map and the invariants):
//!
//! - [`machine`]: the patchboard formats, the component kinds, the compiler
//!   (board + settings → program), the RK4 engine and the meter bookkeeping;
//! - [`analysis`]: linear analysis, spectra, quadrature, minimisation, the
//!   three-way check;
//! - [`study`]: evaluations, sweeps, the optimiser, rescaling, turbulence,
//!   ramp gusts, the imperfection study;
//! - [`present`]: numbers, units, text, CSV and charts as the user reads them;
//! - [`paper`]: McClean's 1960 study itself: the paper's numbers as data,
//!   the forensic search and the report;
//! - [`console`]: the operator's session behind the console.
//!
//! [`output`] writes files atomically; it uses nothing of the crate.
//!
//! No `unsafe` outside `machine/engine/kernel.rs` and
//! `machine/engine/native.rs` (the compiler refuses
//! it); the layer order, a library that prints nothing and component kinds
//! told apart only in `machine/components/` are checked by the test
//! `tests/anacomp/layers.rs`.

#![deny(unsafe_code)]

pub mod analysis;
pub mod console;
pub mod machine;
pub mod output;
pub mod paper;
pub mod present;
pub mod study;
