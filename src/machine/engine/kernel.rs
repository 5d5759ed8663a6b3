//! The folded stepper's hot loop: `out = matrix · z` over a blocked matrix,
//! with the range check of the first rows folded in. This file and
//! [`super::native`] hold every `unsafe` of the crate; here, the AVX2 build
//! of the same arithmetic, reachable only through an [`Avx2`] token that
//! CPU-feature detection alone creates.
//!
//! Both builds use plain multiplies and adds in the same order (no fused
//! multiply-add), so their results are bit-identical on every machine.
//!
//! **Lanes.** [`LaneKernel`] forms the products of four independent runs
//! of one shape at once, laid out by lane (structure of arrays: each
//! matrix entry, `z` entry and `out` entry is four contiguous values, one
//! per lane), so one vector operation serves four runs. Each lane's sums
//! are [`Kernel::product`]'s sums in the same order (`0 + m₀z₀ + m₁z₁ + …`,
//! plain multiplies and adds), so each lane is bit-identical to its run
//! alone; and the four runs' chains of additions are independent, which
//! fills the pipeline that one run's chain leaves waiting on the adder.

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

/// The signature every kernel entry shares: the token (present for the
/// AVX2 entries, which need it), matrix, `z`, `out`, checked blocks,
/// reference.
type Entry = fn(Option<Avx2>, &[f64], &[f64], &mut [f64], usize, f64) -> bool;

/// A product kernel for one width: portable, or AVX2 with its token. The
/// entry is chosen once, so the hot loop makes one indirect call.
#[derive(Debug, Clone, Copy)]
pub struct Kernel {
    entry: Entry,
    avx2: Option<Avx2>,
}

macro_rules! entries {
    ($f:ident, $($k:literal)*) => {
        |width: usize| -> Entry {
            match width {
                $($k => $f::<$k>,)*
                _ => any_width,
            }
        }
    };
}

impl Kernel {
    /// The fastest kernel for `width` on this CPU.
    pub fn best(width: usize) -> Self {
        match Avx2::detect() {
            Some(token) => Self::avx2(width, token),
            None => Self::portable(width),
        }
    }

    /// The portable kernel for `width`.
    pub fn portable(width: usize) -> Self {
        let pick = entries!(portable, 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
        Self {
            entry: pick(width),
            avx2: None,
        }
    }

    /// The AVX2 kernel for `width`; the token proves the CPU has it.
    pub fn avx2(width: usize, token: Avx2) -> Self {
        #[cfg(target_arch = "x86_64")]
        let pick = entries!(avx2_entry, 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
        #[cfg(not(target_arch = "x86_64"))]
        let pick = entries!(portable, 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
        Self {
            entry: pick(width),
            avx2: Some(token),
        }
    }

    /// `out = matrix · z` for a [`blocked`] matrix (rows padded to a
    /// multiple of 4, `z.len()` the width the kernel was made for); returns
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
        (self.entry)(self.avx2, matrix, z, out, checked, reference)
    }
}

/// The portable kernel for width `N` (unrolled).
fn portable<const N: usize>(
    _token: Option<Avx2>,
    matrix: &[f64],
    z: &[f64],
    out: &mut [f64],
    checked: usize,
    reference: f64,
) -> bool {
    let z: &[f64; N] = z.try_into().expect("z has the kernel's width");
    body(matrix, z, out, checked, reference)
}

/// The portable kernel for any width.
fn any_width(
    _token: Option<Avx2>,
    matrix: &[f64],
    z: &[f64],
    out: &mut [f64],
    checked: usize,
    reference: f64,
) -> bool {
    body(matrix, z, out, checked, reference)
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

/// [`body`] compiled for AVX2 for width `N`; only reachable with a token,
/// which proves the CPU supports it.
#[cfg(target_arch = "x86_64")]
fn avx2_entry<const N: usize>(
    token: Option<Avx2>,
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
    let Some(_proof) = token else {
        return body(matrix, z, out, checked, reference);
    };
    let z: &[f64; N] = z.try_into().expect("z has the kernel's width");
    // SAFETY: an `Avx2` token exists only if `Avx2::detect` found AVX2 on
    // the running CPU.
    unsafe { inner::<N>(matrix, z, out, checked, reference) }
}

/// Lanes in one vector of [`LaneKernel`].
pub const LANES: usize = 4;

/// The signature of the lane entries: the token, then as
/// [`LaneKernel::product`].
type LaneEntry = fn(Option<Avx2>, &[f64], &[f64], &mut [f64], usize, f64) -> u8;

macro_rules! lane_entries {
    ($f:ident, $($k:literal)*) => {
        |width: usize| -> LaneEntry {
            match width {
                $($k => $f::<$k>,)*
                _ => lanes_any_width,
            }
        }
    };
}

/// The product of four runs of one width at once, laid out by lane:
/// portable, or AVX2 with its token; the entry is chosen once.
#[derive(Debug, Clone, Copy)]
pub struct LaneKernel {
    entry: LaneEntry,
    avx2: Option<Avx2>,
}

impl LaneKernel {
    /// The fastest lane kernel for `width` on this CPU.
    pub fn best(width: usize) -> Self {
        match Avx2::detect() {
            Some(token) => Self::avx2(width, token),
            None => Self::portable(width),
        }
    }

    /// The portable lane kernel for `width`.
    pub fn portable(width: usize) -> Self {
        let pick = lane_entries!(lanes_portable, 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
        Self {
            entry: pick(width),
            avx2: None,
        }
    }

    /// The AVX2 lane kernel for `width`; the token proves the CPU has it.
    pub fn avx2(width: usize, token: Avx2) -> Self {
        #[cfg(target_arch = "x86_64")]
        let pick = lane_entries!(lanes_avx2, 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
        #[cfg(not(target_arch = "x86_64"))]
        let pick = lane_entries!(lanes_portable, 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
        Self {
            entry: pick(width),
            avx2: Some(token),
        }
    }

    /// `out[r][l] = 0 + matrix[r][0][l]·z[0][l] + matrix[r][1][l]·z[1][l] +
    /// …` for the four lanes `l` of one group, in that order, plain
    /// multiplies and adds: `matrix` holds `rows × width × 4` values (row
    /// by row, each entry's four lanes together), `z` `width × 4`, `out`
    /// `rows × 4`. Returns bit `l` set if lane `l`'s first `checked` rows
    /// are all within `±reference` (clear for NaN).
    #[inline]
    pub fn product(
        &self,
        matrix: &[f64],
        z: &[f64],
        out: &mut [f64],
        checked: usize,
        reference: f64,
    ) -> u8 {
        (self.entry)(self.avx2, matrix, z, out, checked, reference)
    }
}

/// The portable lane kernel for width `N` (unrolled).
fn lanes_portable<const N: usize>(
    _token: Option<Avx2>,
    matrix: &[f64],
    z: &[f64],
    out: &mut [f64],
    checked: usize,
    reference: f64,
) -> u8 {
    let (z, _) = z.as_chunks::<4>();
    let z: &[[f64; 4]; N] = z.try_into().expect("z has the kernel's width");
    lanes_body(matrix, z, out, checked, reference)
}

/// The portable lane kernel for any width.
fn lanes_any_width(
    _token: Option<Avx2>,
    matrix: &[f64],
    z: &[f64],
    out: &mut [f64],
    checked: usize,
    reference: f64,
) -> u8 {
    lanes_body(matrix, z.as_chunks::<4>().0, out, checked, reference)
}

/// The lane product: per lane and row one sum over the columns in order,
/// and the range check of the first `checked` rows. Generic over `z` as a
/// slice or a fixed-size array (so small widths unroll).
#[inline(always)]
fn lanes_body<Z: AsRef<[[f64; 4]]> + ?Sized>(
    matrix: &[f64],
    z: &Z,
    out: &mut [f64],
    checked: usize,
    reference: f64,
) -> u8 {
    let z = z.as_ref();
    let width = z.len();
    let mut ok = [true; 4];
    let rows = out.chunks_exact_mut(4).zip(matrix.chunks_exact(4 * width));
    for (r, (o, row)) in rows.enumerate() {
        let mut acc = [0.0f64; 4];
        for (zi, m) in z.iter().zip(row.chunks_exact(4)) {
            for l in 0..4 {
                acc[l] += m[l] * zi[l];
            }
        }
        if r < checked {
            for (okl, a) in ok.iter_mut().zip(acc) {
                *okl &= a.abs() <= reference;
            }
        }
        o.copy_from_slice(&acc);
    }
    ok.iter()
        .enumerate()
        .fold(0, |m, (l, &o)| m | (u8::from(o) << l))
}

/// The lane kernel in AVX2 for width `N`: one 256-bit multiply and one add
/// per row and column (plain, not fused: the same roundings as
/// [`lanes_body`]); only reachable with a token, which proves the CPU
/// supports it.
#[cfg(target_arch = "x86_64")]
fn lanes_avx2<const N: usize>(
    token: Option<Avx2>,
    matrix: &[f64],
    z: &[f64],
    out: &mut [f64],
    checked: usize,
    reference: f64,
) -> u8 {
    /// # Safety
    /// The CPU must support AVX2; `matrix` holds `out.len() / 4` rows of
    /// `4 N` values.
    #[target_feature(enable = "avx2")]
    unsafe fn inner<const N: usize>(
        matrix: &[f64],
        z: &[[f64; 4]; N],
        out: &mut [f64],
        checked: usize,
        reference: f64,
    ) -> u8 {
        use std::arch::x86_64::*;
        let rows = out.len() / 4;
        // SAFETY: each `z[i]` holds four values.
        let zv: [__m256d; N] = std::array::from_fn(|i| unsafe { _mm256_loadu_pd(z[i].as_ptr()) });
        let row = |r: usize| {
            let mut acc = _mm256_setzero_pd();
            for (i, zi) in zv.iter().enumerate() {
                // SAFETY: row `r < rows` of `matrix` holds `4 N` values.
                let m = unsafe { _mm256_loadu_pd(matrix.as_ptr().add((r * N + i) * 4)) };
                acc = _mm256_add_pd(acc, _mm256_mul_pd(m, *zi));
            }
            acc
        };
        let sign = _mm256_set1_pd(-0.0);
        let limit = _mm256_set1_pd(reference);
        let mut ok = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
        let checked = checked.min(rows);
        for r in 0..checked {
            let acc = row(r);
            let within = _mm256_cmp_pd::<_CMP_LE_OQ>(_mm256_andnot_pd(sign, acc), limit);
            ok = _mm256_and_pd(ok, within);
            // SAFETY: `out` holds `4 rows` values.
            unsafe { _mm256_storeu_pd(out.as_mut_ptr().add(4 * r), acc) };
        }
        for r in checked..rows {
            let acc = row(r);
            // SAFETY: as above.
            unsafe { _mm256_storeu_pd(out.as_mut_ptr().add(4 * r), acc) };
        }
        _mm256_movemask_pd(ok) as u8
    }
    let (zc, _) = z.as_chunks::<4>();
    let zc: &[[f64; 4]; N] = zc.try_into().expect("z has the kernel's width");
    let Some(_proof) = token else {
        return lanes_body(matrix, zc, out, checked, reference);
    };
    assert!(
        out.len().is_multiple_of(4) && matrix.len() >= out.len() * N,
        "a lane matrix is short"
    );
    // SAFETY: an `Avx2` token exists only if `Avx2::detect` found AVX2 on
    // the running CPU; the lengths were checked above.
    unsafe { inner::<N>(matrix, zc, out, checked, reference) }
}
