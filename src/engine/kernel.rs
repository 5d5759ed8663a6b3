//! The folded stepper's hot loop: `out = matrix · z` over a blocked matrix,
//! with the range check of the first rows folded in. Every `unsafe` of the
//! crate is in this file: the AVX2 build of the same arithmetic, reachable
//! only through an [`Avx2`] token that CPU-feature detection alone creates.
//!
//! Both builds use plain multiplies and adds in the same order (no fused
//! multiply-add), so their results are bit-identical on every machine.

/// Proof that the running CPU supports AVX2; only [`Avx2::detect`] makes one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Avx2 {
    _detected: (),
}

impl Avx2 {
    /// The token, if the running CPU reports AVX2.
    pub fn detect() -> Option<Self> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Some(Self { _detected: () });
        }
        None
    }
}

/// Widths `na` with a kernel unrolled at compile time; wider ones use the
/// generic loop.
pub const UNROLLED: usize = 16;

/// A product kernel for one width: portable, or AVX2 with its token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Kernel {
    width: usize,
    avx2: Option<Avx2>,
}

impl Kernel {
    /// The fastest kernel for `width` on this CPU.
    pub fn best(width: usize) -> Self {
        Self {
            width,
            avx2: Avx2::detect(),
        }
    }

    /// The portable kernel for `width`.
    pub fn portable(width: usize) -> Self {
        Self { width, avx2: None }
    }

    /// The AVX2 kernel for `width`; the token proves the CPU has it.
    pub fn avx2(width: usize, token: Avx2) -> Self {
        Self {
            width,
            avx2: Some(token),
        }
    }

    /// `out = matrix · z` for a [`blocked`] matrix (rows padded to a
    /// multiple of 4, `z.len()` equal to the kernel's width); returns
    /// whether every row of the first `checked` blocks is within
    /// `±reference` (false for NaN).
    #[inline]
    pub fn product(
        &self,
        matrix: &[f64],
        z: &[f64],
        out: &mut [f64],
        checked: usize,
        reference: f64,
    ) -> bool {
        assert_eq!(z.len(), self.width, "z must have the kernel's width");
        assert!(
            matrix.len() >= out.len() * self.width,
            "the matrix must cover every output row"
        );
        macro_rules! dispatch {
            ($($k:literal)*) => {{
                #[cfg(target_arch = "x86_64")]
                if let Some(token) = self.avx2 {
                    match self.width {
                        $($k => return product_avx2::<$k>(token, matrix, z, out, checked, reference),)*
                        _ => {}
                    }
                }
                match self.width {
                    $($k => body(matrix, <&[f64; $k]>::try_from(z).expect("width checked"), out, checked, reference),)*
                    _ => body(matrix, z, out, checked, reference),
                }
            }};
        }
        dispatch!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
    }
}

/// Lays a row-major `rows × na` matrix out in blocks of 4 rows, each block
/// column by column, so one column of a block is 4 contiguous values that
/// multiply one `z[i]`: a vector operation on any x86-64.
pub fn blocked(row_major: &[f64], na: usize) -> Vec<f64> {
    let rows = row_major.len() / na;
    let padded = rows.div_ceil(4) * 4;
    let mut out = vec![0.0; padded * na];
    for r in 0..rows {
        for i in 0..na {
            out[(r / 4) * 4 * na + 4 * i + r % 4] = row_major[r * na + i];
        }
    }
    out
}

/// The blocked product: four independent sums per block, plain multiplies
/// and adds, and the range check of the first `checked` blocks. Generic
/// over `z` as a slice or a fixed-size array (so small widths unroll).
#[inline(always)]
fn body<Z: AsRef<[f64]> + ?Sized>(
    matrix: &[f64],
    z: &Z,
    out: &mut [f64],
    checked: usize,
    reference: f64,
) -> bool {
    let z = z.as_ref();
    let na = z.len();
    let mut ok = true;
    for (b, (o, block)) in out
        .chunks_exact_mut(4)
        .zip(matrix.chunks_exact(4 * na))
        .enumerate()
    {
        let mut acc = [0.0f64; 4];
        for (i, zi) in z.iter().enumerate() {
            let col = &block[4 * i..4 * i + 4];
            for r in 0..4 {
                acc[r] += col[r] * zi;
            }
        }
        if b < checked {
            for a in acc {
                ok &= a.abs() <= reference;
            }
        }
        o.copy_from_slice(&acc);
    }
    ok
}

/// [`body`] compiled for AVX2; the token proves the CPU supports it.
#[cfg(target_arch = "x86_64")]
#[inline]
fn product_avx2<const N: usize>(
    _token: Avx2,
    matrix: &[f64],
    z: &[f64],
    out: &mut [f64],
    checked: usize,
    reference: f64,
) -> bool {
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    unsafe fn inner<const N: usize>(
        matrix: &[f64],
        z: &[f64; N],
        out: &mut [f64],
        checked: usize,
        reference: f64,
    ) -> bool {
        body(matrix, z, out, checked, reference)
    }
    let z: &[f64; N] = z.try_into().expect("width checked");
    // SAFETY: an `Avx2` token exists only if `Avx2::detect` found AVX2 on
    // the running CPU.
    unsafe { inner::<N>(matrix, z, out, checked, reference) }
}
