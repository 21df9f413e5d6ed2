//! Run-time choice of 256-bit vector code for the hot loops.
//!
//! The crate is built for the baseline x86-64 target (128-bit SSE2). The loops that
//! dominate a solve (the rotations of `J`, `J' a`, the residuals `A z`, the axpys)
//! are compiled a second time with AVX enabled and picked at run time when the CPU
//! has it. The two versions perform the same IEEE operations in the same order: the
//! loops are element-wise or reduce into a fixed set of partial sums, and no
//! multiply–add is ever fused (Rust does not contract floating-point expressions), so
//! the results are bit-identical whichever version runs. The unit tests check that.

/// Runs the CPU feature detection that picks the vector code, if it has not run yet.
///
/// The detection is done once per process and cached by std, but that once is
/// expensive where `cpuid` traps to a hypervisor (about 30 us on the project's virtual
/// machine, as much as a whole warm step solve). Latency-critical processes call this at
/// start, so that their first solve does not pay it.
pub fn detect_cpu_features() {
    std::hint::black_box(avx());
}

/// Whether some entry of `v` is infinite or NaN.
///
/// `x * 0` is NaN exactly when `x` is not finite, and four independent sums of such
/// products vectorise and run to the end without a test per entry (a chain of tests
/// with an early exit does neither; every caller expects the answer "no").
pub(crate) fn any_non_finite(v: &[f64]) -> bool {
    let mut lanes = [0.0_f64; 4];
    let mut chunks = v.chunks_exact(4);
    for c in &mut chunks {
        for (lane, x) in lanes.iter_mut().zip(c) {
            *lane += x * 0.0;
        }
    }
    for (lane, x) in lanes.iter_mut().zip(chunks.remainder()) {
        *lane += x * 0.0;
    }
    lanes.iter().any(|l| l.is_nan())
}

/// Whether the AVX versions can run on this CPU (the detection is cached by std).
#[inline]
pub(crate) fn avx() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Defines `$name` as a dispatcher between `$imp::<false>` (an `#[inline(always)]`
/// method with the body, generic over `const AVX: bool`) compiled for the baseline and
/// `$imp::<true>` compiled with AVX enabled (where it may call [`dot_avx`]).
macro_rules! multiversion {
    ($(#[$m:meta])* $vis:vis fn $name:ident / $avx:ident = $imp:ident(&mut self $(, $a:ident: $t:ty)*) $(-> $r:ty)?) => {
        $(#[$m])*
        $vis fn $name(&mut self $(, $a: $t)*) $(-> $r)? {
            #[cfg(target_arch = "x86_64")]
            if $crate::simd::avx() {
                // SAFETY: the CPU supports AVX (detected at run time just above).
                return unsafe { self.$avx($($a),*) };
            }
            self.$imp::<false>($($a),*)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx")]
        unsafe fn $avx(&mut self $(, $a: $t)*) $(-> $r)? {
            self.$imp::<true>($($a),*)
        }
    };
    ($(#[$m:meta])* $vis:vis fn $name:ident / $avx:ident = $imp:ident(&self $(, $a:ident: $t:ty)*) $(-> $r:ty)?) => {
        $(#[$m])*
        $vis fn $name(&self $(, $a: $t)*) $(-> $r)? {
            #[cfg(target_arch = "x86_64")]
            if $crate::simd::avx() {
                // SAFETY: the CPU supports AVX (detected at run time just above).
                return unsafe { self.$avx($($a),*) };
            }
            self.$imp::<false>($($a),*)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx")]
        unsafe fn $avx(&self $(, $a: $t)*) $(-> $r)? {
            self.$imp::<true>($($a),*)
        }
    };
}

pub(crate) use multiversion;

/// Dot product with eight partial sums in a fixed order: lane `k` of the partial sums
/// accumulates the products `x[8i + k] y[8i + k]`, then
/// `((s0 + s4) + (s2 + s6)) + ((s1 + s5) + (s3 + s7))`, then the tail in order.
/// Identical in [`dot_avx`], so the two give the same bits.
#[inline(always)]
pub(crate) fn dot(x: &[f64], y: &[f64]) -> f64 {
    let len = x.len().min(y.len());
    let (x, y) = (&x[..len], &y[..len]);
    let mut acc = [0.0; 8];
    let xc = x.chunks_exact(8);
    let yc = y.chunks_exact(8);
    let (xr, yr) = (xc.remainder(), yc.remainder());
    for (a, b) in xc.zip(yc) {
        for k in 0..8 {
            acc[k] += a[k] * b[k];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[2] + acc[6])) + ((acc[1] + acc[5]) + (acc[3] + acc[7]));
    for (a, b) in xr.iter().zip(yr) {
        s += a * b;
    }
    s
}

/// [`dot`] with two 256-bit accumulators (the same operations, lane for lane).
///
/// # Safety
/// The CPU must support AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
pub(crate) unsafe fn dot_avx(x: &[f64], y: &[f64]) -> f64 {
    use std::arch::x86_64::{
        _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_setzero_pd, _mm256_storeu_pd,
    };
    let len = x.len().min(y.len());
    let (x, y) = (&x[..len], &y[..len]);
    let chunks = len / 8;
    let mut lo = _mm256_setzero_pd();
    let mut hi = _mm256_setzero_pd();
    for c in 0..chunks {
        // SAFETY: 8 c + 8 <= len, so the eight loads from each slice are in bounds.
        unsafe {
            let px = x.as_ptr().add(8 * c);
            let py = y.as_ptr().add(8 * c);
            lo = _mm256_add_pd(lo, _mm256_mul_pd(_mm256_loadu_pd(px), _mm256_loadu_pd(py)));
            hi = _mm256_add_pd(
                hi,
                _mm256_mul_pd(_mm256_loadu_pd(px.add(4)), _mm256_loadu_pd(py.add(4))),
            );
        }
    }
    let mut acc = [0.0; 8];
    // SAFETY: `acc` holds eight f64.
    unsafe {
        _mm256_storeu_pd(acc.as_mut_ptr(), lo);
        _mm256_storeu_pd(acc.as_mut_ptr().add(4), hi);
    }
    let mut s = ((acc[0] + acc[4]) + (acc[2] + acc[6])) + ((acc[1] + acc[5]) + (acc[3] + acc[7]));
    for k in 8 * chunks..len {
        s += x[k] * y[k];
    }
    s
}

/// [`dot`] or [`dot_avx`], chosen at compile time inside a multiversioned body.
#[inline(always)]
pub(crate) fn dot_with<const AVX: bool>(x: &[f64], y: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if AVX {
        // SAFETY: `AVX` is true only in the bodies compiled by `multiversion!` for the
        // AVX branch, which runs only after the CPU was found to support AVX.
        return unsafe { dot_avx(x, y) };
    }
    dot(x, y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every length up to three chunks and a remainder, every position, every kind of
    /// non-finite value; finite extremes (f64::MAX, subnormals, -0) are no alarm.
    #[test]
    fn a_non_finite_entry_is_found_wherever_it_is() {
        for len in 0..13 {
            let finite: Vec<f64> = (0..len)
                .map(|i| match i % 4 {
                    0 => f64::MAX,
                    1 => -f64::MIN_POSITIVE / 4.0,
                    2 => -0.0,
                    _ => i as f64,
                })
                .collect();
            assert!(!any_non_finite(&finite), "len {len}");
            for at in 0..len {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut v = finite.clone();
                    v[at] = bad;
                    assert!(any_non_finite(&v), "len {len}, {bad} at {at}");
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_dot_is_bit_identical() {
        if !avx() {
            return;
        }
        let mut state = 0x1234_5678_9abc_def0_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for len in 0..70 {
            let x: Vec<f64> = (0..len).map(|k| next() * 10f64.powi(k % 7 - 3)).collect();
            let y: Vec<f64> = (0..len).map(|_| next()).collect();
            // SAFETY: AVX was detected above.
            let v = unsafe { dot_avx(&x, &y) };
            assert_eq!(v.to_bits(), dot(&x, &y).to_bits(), "len {len}");
        }
    }
}
