//! The folded stepper's hot loop: `out = matrix · z` over a blocked matrix,
//! with the range check of the first rows folded in. Every `unsafe` of the
//! crate is in this file: the AVX2 build of the same arithmetic, reachable
//! only through an [`Avx2`] token that CPU-feature detection alone creates.
//!
//! Both builds use plain multiplies and adds in the same order (no fused
//! multiply-add), so their results are bit-identical on every machine.
//!
//! **Four lanes.** [`Kernel::product_four`] forms the products of four
//! independent runs of one width at once, interleaved column by column:
//! each run's sums are the same sums in the same order as
//! [`Kernel::product`]'s (so bit-identical), but four chains of additions
//! are in flight instead of one, which fills the pipeline that one run's
//! chain leaves waiting on the adder's latency.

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

/// Four lanes' matrices, `z`s and `out`s, for [`Kernel::product_four`].
pub struct Four<'a> {
    /// Each lane's [`blocked`] matrix (all of one shape).
    pub matrix: [&'a [f64]; 4],
    /// Each lane's `z`, of the kernel's width.
    pub z: [&'a [f64]; 4],
    /// Each lane's `out`.
    pub out: [&'a mut [f64]; 4],
}

/// The signature of the four-lane entries: token, lanes, checked blocks,
/// reference.
type FourEntry = fn(Option<Avx2>, Four, usize, f64) -> [bool; 4];

/// A product kernel for one width: portable, or AVX2 with its token. The
/// entry is chosen once, so the hot loop makes one indirect call.
#[derive(Debug, Clone, Copy)]
pub struct Kernel {
    entry: Entry,
    /// The four-lane entry, for the unrolled widths.
    four: Option<FourEntry>,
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

macro_rules! four_entries {
    ($f:ident, $($k:literal)*) => {
        |width: usize| -> Option<FourEntry> {
            match width {
                $($k => Some($f::<$k>),)*
                _ => None,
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
        let four = four_entries!(portable_four, 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
        Self {
            entry: pick(width),
            four: four(width),
            avx2: None,
        }
    }

    /// The AVX2 kernel for `width`; the token proves the CPU has it.
    pub fn avx2(width: usize, token: Avx2) -> Self {
        #[cfg(target_arch = "x86_64")]
        let pick = entries!(avx2_entry, 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
        #[cfg(not(target_arch = "x86_64"))]
        let pick = entries!(portable, 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
        #[cfg(target_arch = "x86_64")]
        let four = four_entries!(avx2_four, 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
        #[cfg(not(target_arch = "x86_64"))]
        let four = four_entries!(portable_four, 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
        Self {
            entry: pick(width),
            four: four(width),
            avx2: Some(token),
        }
    }

    /// Whether [`Kernel::product_four`] serves this width.
    pub fn has_four(&self) -> bool {
        self.four.is_some()
    }

    /// [`Kernel::product`] of four lanes of this kernel's width at once
    /// (bit-identical to four calls); `None` for a width it does not serve
    /// ([`Kernel::has_four`]).
    #[inline]
    pub fn product_four(&self, lanes: Four, checked: usize, reference: f64) -> Option<[bool; 4]> {
        self.four
            .map(|entry| entry(self.avx2, lanes, checked, reference))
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

/// The portable four-lane kernel for width `N`.
fn portable_four<const N: usize>(
    _token: Option<Avx2>,
    lanes: Four,
    checked: usize,
    reference: f64,
) -> [bool; 4] {
    body_four::<N>(lanes, checked, reference)
}

/// The four-lane product: per lane exactly [`body`]'s sums, the lanes'
/// blocks formed one after another in straight-line code (`N` unrolled),
/// so the processor runs their four chains of additions side by side.
#[inline(always)]
fn body_four<const N: usize>(lanes: Four, checked: usize, reference: f64) -> [bool; 4] {
    let Four { matrix, z, out } = lanes;
    let z: [&[f64; N]; 4] = z.map(|z| z.try_into().expect("z has the kernel's width"));
    let [o0, o1, o2, o3] = out;
    let [m0, m1, m2, m3] = matrix;
    let mut ok = [true; 4];
    let rows = o0
        .chunks_exact_mut(4)
        .zip(o1.chunks_exact_mut(4))
        .zip(o2.chunks_exact_mut(4).zip(o3.chunks_exact_mut(4)));
    let blocks = m0
        .chunks_exact(4 * N)
        .zip(m1.chunks_exact(4 * N))
        .zip(m2.chunks_exact(4 * N).zip(m3.chunks_exact(4 * N)));
    for (b, (((a0, a1), (a2, a3)), ((b0, b1), (b2, b3)))) in rows.zip(blocks).enumerate() {
        let acc = [
            block_sums(b0, z[0]),
            block_sums(b1, z[1]),
            block_sums(b2, z[2]),
            block_sums(b3, z[3]),
        ];
        if b < checked {
            for (okl, accl) in ok.iter_mut().zip(&acc) {
                for a in accl {
                    *okl &= a.abs() <= reference;
                }
            }
        }
        a0.copy_from_slice(&acc[0]);
        a1.copy_from_slice(&acc[1]);
        a2.copy_from_slice(&acc[2]);
        a3.copy_from_slice(&acc[3]);
    }
    ok
}

/// One block's four sums, as [`body`] forms them.
#[inline(always)]
fn block_sums<const N: usize>(block: &[f64], z: &[f64; N]) -> [f64; 4] {
    let mut acc = [0.0f64; 4];
    for (i, zi) in z.iter().enumerate() {
        let col = &block[4 * i..4 * i + 4];
        for r in 0..4 {
            acc[r] += col[r] * zi;
        }
    }
    acc
}

/// The four-lane product in AVX2 for width `N`: one 256-bit multiply and
/// one add per lane and column of a block (plain, not fused: the same
/// roundings as [`body_four`]); only reachable with a token, which proves
/// the CPU supports it.
#[cfg(target_arch = "x86_64")]
fn avx2_four<const N: usize>(
    token: Option<Avx2>,
    lanes: Four,
    checked: usize,
    reference: f64,
) -> [bool; 4] {
    /// # Safety
    /// The CPU must support AVX2; every matrix holds `out.len() / 4`
    /// blocks of `4 N` values and every `z` `N`.
    #[target_feature(enable = "avx2")]
    unsafe fn inner<const N: usize>(lanes: Four, checked: usize, reference: f64) -> [bool; 4] {
        use std::arch::x86_64::*;
        let Four { matrix, z, out } = lanes;
        let blocks = out[0].len() / 4;
        let mut ok = [true; 4];
        for b in 0..blocks {
            let mut acc = [_mm256_setzero_pd(); 4];
            for i in 0..N {
                for l in 0..4 {
                    // SAFETY: in bounds by the checks before the call.
                    let col = unsafe { _mm256_loadu_pd(matrix[l].as_ptr().add(b * 4 * N + 4 * i)) };
                    let zi = _mm256_set1_pd(unsafe { *z[l].get_unchecked(i) });
                    acc[l] = _mm256_add_pd(acc[l], _mm256_mul_pd(col, zi));
                }
            }
            for l in 0..4 {
                let mut sums = [0.0f64; 4];
                // SAFETY: `sums` holds four values.
                unsafe { _mm256_storeu_pd(sums.as_mut_ptr(), acc[l]) };
                if b < checked {
                    for a in sums {
                        ok[l] &= a.abs() <= reference;
                    }
                }
                out[l][4 * b..4 * b + 4].copy_from_slice(&sums);
            }
        }
        ok
    }
    let Some(_proof) = token else {
        return body_four::<N>(lanes, checked, reference);
    };
    let blocks = lanes.out[0].len() / 4;
    for l in 0..4 {
        assert!(lanes.z[l].len() == N && lanes.out[l].len() == 4 * blocks);
        assert!(
            lanes.matrix[l].len() >= blocks * 4 * N,
            "a lane's matrix is short"
        );
    }
    // SAFETY: an `Avx2` token exists only if `Avx2::detect` found AVX2 on
    // the running CPU; the lengths were checked above.
    unsafe { inner::<N>(lanes, checked, reference) }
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
