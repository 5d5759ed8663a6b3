//! Exact and numerical analysis of a compiled program: the [`linear`]
//! analysis (eigenvalues, Lyapunov, transfer functions), gust [`spectrum`]s,
//! [`quadrature`] on `[0, ∞)`, the [`transfer`] between two jacks,
//! one-dimensional [`minimize`]ation, the three-way [`check`] of every
//! meter, and [`step_advice`] (how closely RK4 follows each mode at a
//! step).
//!
//! **May use:** `machine/`.

pub mod check;
pub mod eigen;
pub mod linear;
pub mod minimize;
pub mod quadrature;
pub mod spectrum;
pub mod step_advice;
pub mod transfer;

/// Numbers uniform on [−1, 1) from `seed` (xorshift64), for the unit tests'
/// random matrices.
#[cfg(test)]
pub(crate) fn uniform_numbers(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}
