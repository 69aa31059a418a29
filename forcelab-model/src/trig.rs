//! Sine and cosine of a joint angle together, in plain IEEE arithmetic (the algorithm of
//! fdlibm, Sun Microsystems 1993, as FreeBSD's msun carries it: Cody-Waite reduction by pi/2 in
//! three parts, then the minimax kernels on [-pi/4, pi/4]; errors under one unit in the last
//! place).
//!
//! Why not `f64::sin_cos`: every kinematics pass evaluates one pair per joint, and glibc's
//! `sincos` (with its rounding-mode save and restore) was a fifth of the mass matrix's instructions.
//! This one shares the reduction between sine and cosine and inlines; and it is the same on
//! every machine, where glibc picks a different code path (`__sincos_fma`) by CPU, so traces no
//! longer depend on the host's libm. Arguments beyond 2^19 rad, infinities and NaN go to the
//! standard library.

// fdlibm's constants are kept digit for digit as published, so that they can be checked
// against its source; each literal is exactly the double fdlibm uses.
#![allow(clippy::excessive_precision)]

/// `(sin x, cos x)`.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let ax = x.abs();
    if ax < TINY {
        // sin x = x and cos x = 1 to the last bit (and the sign of -0 kept).
        return (x, 1.0);
    }
    if ax <= FRAC_PI_4_BOUND {
        return (kernel_sin(x, 0.0, false), kernel_cos(x, 0.0));
    }
    // NaN fails every comparison: it goes to the standard library with the infinities.
    if ax >= MEDIUM_LIMIT || ax.is_nan() {
        return x.sin_cos();
    }
    let (n, y0, y1) = reduce(x);
    let s = kernel_sin(y0, y1, true);
    let c = kernel_cos(y0, y1);
    match n & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// The largest double at or below pi/4 that fdlibm's kernels take unreduced (its `0x3fe921fb`
/// high word, i.e. 0.785398...).
const FRAC_PI_4_BOUND: f64 = 0.785_398_006_439_208_984_375;
/// 2^-27: below it x^3 / 6 is under half an ulp of x.
const TINY: f64 = 7.450_580_596_923_828_125e-9;
/// The reduction below is exact for |x| < 2^20 pi/2; stop well short of it.
const MEDIUM_LIMIT: f64 = 524_288.0;

const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;
// pi/2 = PIO2_1 + PIO2_1T, = PIO2_1 + PIO2_2 + PIO2_2T, = PIO2_1 + PIO2_2 + PIO2_3 + PIO2_3T;
// each PIO2_k has 33 significant bits, so n * PIO2_k is exact for |n| < 2^20.
const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_2T: f64 = 2.022_266_248_795_950_631_54e-21;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;
const PIO2_3T: f64 = 8.478_427_660_368_899_569_97e-32;

/// `x = n pi/2 + (y0 + y1)` with |y0 + y1| <= pi/4 (fdlibm's `__ieee754_rem_pio2`, medium case).
#[inline(always)]
fn reduce(x: f64) -> (i64, f64, f64) {
    // Round to nearest (ties to even) by the 1.5 * 2^52 trick: no SSE4.1 `roundsd` needed.
    const SHIFTER: f64 = 6_755_399_441_055_744.0;
    let fnum = (x * INV_PIO2 + SHIFTER) - SHIFTER;
    let n = fnum as i64;
    let mut r = x - fnum * PIO2_1;
    let mut w = fnum * PIO2_1T;
    let exponent = |v: f64| ((v.to_bits() >> 52) & 0x7ff) as i64;
    let j = exponent(x);
    let mut y0 = r - w;
    // Cancellation: where r - w lost more than 16 (then 49) bits, subtract the next part.
    if j - exponent(y0) > 16 {
        (r, w) = next_part(r, fnum, PIO2_2, PIO2_2T);
        y0 = r - w;
        if j - exponent(y0) > 49 {
            (r, w) = next_part(r, fnum, PIO2_3, PIO2_3T);
            y0 = r - w;
        }
    }
    let y1 = (r - y0) - w;
    (n, y0, y1)
}

/// One more part of pi/2 off the remainder `r`: the new remainder and what it still owes.
#[inline(always)]
fn next_part(r: f64, fnum: f64, part: f64, tail: f64) -> (f64, f64) {
    let w = fnum * part;
    let r_next = r - w;
    (r_next, fnum * tail - ((r - r_next) - w))
}

/// sin(x + y) for |x| <= pi/4, y the tail of x (fdlibm's `__kernel_sin`).
#[inline(always)]
fn kernel_sin(x: f64, y: f64, has_tail: bool) -> f64 {
    const S1: f64 = -1.666_666_666_666_663_243_48e-1;
    const S2: f64 = 8.333_333_333_322_489_461_24e-3;
    const S3: f64 = -1.984_126_982_985_794_931_34e-4;
    const S4: f64 = 2.755_731_370_707_006_767_89e-6;
    const S5: f64 = -2.505_076_025_340_686_341_95e-8;
    const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    if has_tail {
        x - ((z * (0.5 * y - v * r) - y) - v * S1)
    } else {
        x + v * (S1 + z * r)
    }
}

/// cos(x + y) for |x| <= pi/4 (fdlibm's `__kernel_cos`, FreeBSD's form).
#[inline(always)]
fn kernel_cos(x: f64, y: f64) -> f64 {
    const C1: f64 = 4.166_666_666_666_660_190_37e-2;
    const C2: f64 = -1.388_888_888_887_410_957_49e-3;
    const C3: f64 = 2.480_158_728_947_672_941_78e-5;
    const C4: f64 = -2.755_731_435_139_066_330_35e-7;
    const C5: f64 = 2.087_572_321_298_174_827_90e-9;
    const C6: f64 = -1.135_964_755_778_819_482_65e-11;
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// Distance in units in the last place (same sign assumed near the value).
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        let key = |v: f64| {
            let bits = v.to_bits() as i64;
            if bits < 0 { i64::MIN - bits } else { bits }
        };
        (key(a) - key(b)).unsigned_abs()
    }

    /// Against the standard library (glibc's correctly rounded sin and cos in practice): every
    /// result within one ulp, most identical, at 2 million random angles over the joint range
    /// and beyond, and near every multiple of pi/4 up to 1000 rad, where the reduction cancels.
    #[test]
    fn agrees_with_the_standard_library_to_one_ulp() {
        let mut rng = SplitMix64::new(11);
        let mut worst = 0;
        let mut identical = 0usize;
        let mut total = 0usize;
        let mut check = |x: f64| {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            for (ours, theirs) in [(s, s0), (c, c0)] {
                let d = ulps(ours, theirs);
                assert!(d <= 1, "x = {x:e}: {ours:e} vs {theirs:e} ({d} ulps)");
                worst = worst.max(d);
                identical += usize::from(d == 0);
                total += 1;
            }
        };
        for k in 0..2_000_000 {
            let scale = [4.0, 40.0, 4000.0, 400_000.0][k % 4];
            check(scale * (2.0 * rng.next_f64() - 1.0));
        }
        for k in -4000i32..=4000 {
            let x = f64::from(k) * std::f64::consts::FRAC_PI_4;
            for d in [-2, -1, 0, 1, 2] {
                check(f64::from_bits((x.to_bits() as i64 + d) as u64));
            }
        }
        eprintln!("{identical} of {total} results identical to the standard library's, the rest within {worst} ulp");
        assert!(worst <= 1);
        assert!(
            identical as f64 > 0.9 * total as f64,
            "{identical} of {total} identical"
        );
    }

    #[test]
    fn small_exact_and_special_arguments() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert!(sin_cos(-0.0).0.is_sign_negative());
        assert_eq!(sin_cos(1e-30), (1e-30, 1.0));
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
        // Beyond the reduction's range: the standard library's answer.
        assert_eq!(sin_cos(1e7), 1e7f64.sin_cos());
        assert_eq!(sin_cos(-3e6), (-3e6f64).sin_cos());
    }
}
