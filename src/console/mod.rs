//! The operator at the machine: the [`session`] (board, settings in force,
//! history, kept runs, undo) that takes a command line and returns text,
//! and the live [`scope`] over a session (keys in, a view of strings and
//! points out).
//! No terminal code: the front ends in `src/cli/` read keys and lines.
//!
//! **May use:** `machine/`, `analysis/`, `study/`, `present/`, `paper/`,
//! and `output`.

pub mod scope;
pub mod session;
