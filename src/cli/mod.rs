//! Commands of the binary kept in files of their own: the operator's
//! console, `run --watch`, `run`'s output names and `--compare`, `scale`,
//! and the JSON of `sweep`, `optimize` and `check`.

pub mod compare;
pub mod console;
pub mod json;
pub mod scale;
pub mod watch;
