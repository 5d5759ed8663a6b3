//! anacomp: a virtual 1960 electronic analogue computer.
//!
//! A patchboard file ([`board`]) of component kinds ([`components`]) is
//! compiled ([`compiler`]) into a flat [`program`], run with fixed-step RK4
//! through IC → OP → HOLD ([`engine`]), and its integral-square meters are
//! converted back to physical mean squares ([`bookkeeping`]). [`render`]
//! draws strip-chart traces, [`sheet`] prints a board as an operator's
//! setting sheet, [`output`] writes files atomically; [`reference`] holds
//! the hand-written yardsticks; [`turbulence`] runs noise-driven boards
//! many times over (Etkin's theorem by experiment); [`session`] is the
//! operator's console and [`record`] keeps runs so they can be compared;
//! [`scale`] rescales a sheet as an operator did after an overload;
//! [`readout`] is a run, and a sweep, as the operator reads them, as text.
//! See ARCHITECTURE.md for the data flow and
//! invariants.

pub mod board;
pub mod bookkeeping;
pub mod check;
pub mod compiler;
pub mod components;
pub mod diagnostics;
pub mod engine;
pub mod forensics;
pub mod fuzz;
pub mod gusts;
pub mod imperfections;
pub mod linear;
pub mod minimize;
pub mod optimize;
pub mod output;
pub mod paper;
pub mod plots;
pub mod present;
pub mod profile;
pub mod program;
pub mod quadrature;
pub mod readout;
pub mod record;
pub mod reference;
pub mod render;
pub mod report;
pub mod scale;
pub mod session;
pub mod sheet;
pub mod spectrum;
pub mod study;
pub mod turbulence;
