/// atan2(y, x), inlined instead of libm's: glibc's takes about 16 ns, and a
/// wrapping pathway calls it in every rhs (a geodesic's angle) and in
/// prepare. Within 2 ulp of glibc's atan2 wherever both |x| and |y| are at
/// most 2¹⁰⁰⁰ and one is at least 2⁻¹⁰⁰⁰; libm elsewhere (zeros, subnormal
/// pairs, NaN and infinities).
///
/// t = min(|x|, |y|)/max(|x|, |y|) ∈ [0, 1] is reduced by the identity
/// atan t = atan c + atan((t − c)/(1 + t c)) with c = 0, 1/2 or 1, so that
/// |u| ≤ 1/4 and one division forms u from the two magnitudes (n − c d is
/// exact there: Sterbenz). A near-minimax polynomial in u², in Estrin form,
/// gives atan u; the octant is applied as π/2 − r, π − r or π/2 + r with
/// the constants' low parts carried, and the sign is y's.
#[inline(always)]
#[allow(clippy::approx_constant, clippy::excessive_precision, clippy::unreadable_literal)]
fn atan2(y: f64, x: f64) -> f64 {
    // 2¹⁰⁰⁰: d + c n cannot overflow below it.
    const LIMIT: f64 = 1.0715086071862673e301;
    // 2⁻¹⁰⁰⁰: from d ≥ 2⁻¹⁰⁰⁰ on, c d and c n are exact wherever c ≠ 0.
    const SMALL: f64 = 9.332636185032189e-302;
    // atan u = u + u³·P(u²) for |u| ≤ 1/4.
    const P: [f64; 9] = [
        -0.3333333333333333,
        0.19999999999998933,
        -0.1428571428525851,
        0.11111111035986847,
        -0.09090902874969416,
        0.07692017877237385,
        -0.06658687414697743,
        0.057529943904780285,
        -0.041034266985419496,
    ];
    // atan(1/2) and π/4 as high and low parts.
    const ATAN_HALF: [f64; 2] = [0.4636476090008061, 2.2698777452961687e-17];
    const QUARTER_PI: [f64; 2] = [0.7853981633974483, 3.061616997868383e-17];
    const HALF_PI: [f64; 2] = [1.5707963267948966, 6.123233995736766e-17];
    const PI: [f64; 2] = [3.141592653589793, 1.2246467991473532e-16];
    let ax = x.abs();
    let ay = y.abs();
    if !(ax <= LIMIT && ay <= LIMIT && (ax >= SMALL || ay >= SMALL)) {
        return y.atan2(x);
    }
    let swap = ay > ax;
    let n = if swap { ax } else { ay };
    let d = if swap { ay } else { ax };
    // 4n is exact, so t < 1/4 is decided without rounding (and without
    // underflow for subnormal d).
    let big = 4.0 * n >= 3.0 * d;
    let mid = 4.0 * n >= d;
    let c = if big {
        1.0
    } else if mid {
        0.5
    } else {
        0.0
    };
    let base = if big {
        QUARTER_PI
    } else if mid {
        ATAN_HALF
    } else {
        [0.0, 0.0]
    };
    let u = (n - c * d) / (d + c * n);
    let z = u * u;
    let z2 = z * z;
    let z4 = z2 * z2;
    let z8 = z4 * z4;
    let q = ((P[0] + z * P[1]) + z2 * (P[2] + z * P[3]))
        + z4 * ((P[4] + z * P[5]) + z2 * (P[6] + z * P[7]))
        + z8 * P[8];
    let r = base[0] + (base[1] + (u + (u * z) * q));
    let neg = x < 0.0;
    let turn = if swap {
        HALF_PI
    } else if neg {
        PI
    } else {
        [0.0, 0.0]
    };
    let s = if neg != swap { -r } else { r };
    (turn[0] + (turn[1] + s)).copysign(y)
}
