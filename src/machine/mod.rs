//! The machine itself, the lower half of the house: the patchboard and pot
//! sheet formats ([`board`]) with their [`diagnostics`], the 1960 machine's
//! [`profile`], one file per component kind ([`components`]), the
//! [`compiler`] (board + settings → [`program`] and [`setup`]), the RK4 [`engine`] and the
//! meter [`bookkeeping`].
//!
//! **May use:** nothing of the crate outside `machine/`. Nothing here
//! formats text for a user beyond a problem's own message.

pub mod board;
pub mod bookkeeping;
pub mod compiler;
pub mod components;
pub mod diagnostics;
pub mod engine;
pub mod input;
pub mod limits;
pub mod number;
pub mod profile;
pub mod program;
pub mod setup;
pub mod units;
