/// sin and cos of each of `L` angles, inlined instead of libm calls.
///
/// The argument is reduced by π/2 (Cody–Waite, π/2 in four pieces whose
/// first three have 33 significant bits, so k·Pᵢ is exact for |k| ≤ 2²⁰)
/// and both kernels are near-minimax polynomials on [−π/4, π/4], evaluated
/// in Estrin form for a short dependency chain. The quadrant is applied
/// with bit operations, without branches, and every lane runs the same
/// arithmetic, so each angle gets the same bits however many are computed
/// together. Results are within 2 ulp of
/// glibc's sin and cos for 2⁻²⁶ ≤ |x| ≤ 823549 (2¹⁹·π/2); outside that
/// range, and for NaN and infinities, libm is called.
#[inline(always)]
#[allow(clippy::approx_constant, clippy::excessive_precision, clippy::unreadable_literal)]
fn sincos<const L: usize>(x: [f64; L]) -> [(f64, f64); L] {
    const REDUCE_LIMIT: f64 = 823549.0;
    // Below 2⁻²⁶, sin x = x and cos x = 1 once rounded (libm keeps −0's sign).
    const TINY: f64 = 1.4901161193847656e-8;
    const TWO_OVER_PI: f64 = 0.6366197723675814;
    // 1.5·2⁵²: adding and subtracting it rounds to the nearest integer.
    const ROUND: f64 = 6755399441055744.0;
    const P1: f64 = 1.5707963267341256;
    const P2: f64 = 6.077100506303966e-11;
    const P3: f64 = 2.0222662487111665e-21;
    const P4: f64 = 8.4784276603689e-32;
    // sin r = r + r³·S(r²), cos r = 1 − r²/2 + r⁴·C(r²).
    const S: [f64; 6] = [
        -0.16666666666666666,
        0.008333333333330948,
        -0.00019841269836756774,
        2.7557316101617874e-6,
        -2.505113165023518e-8,
        1.5918115263265974e-10,
    ];
    const C: [f64; 6] = [
        0.041666666666666664,
        -0.0013888888888887398,
        2.480158729876456e-5,
        -2.7557317271145144e-7,
        2.087614614655861e-9,
        -1.1382623647474604e-11,
    ];
    let mut out = [(0.0, 0.0); L];
    // The lanes run the same branch-free arithmetic, so that two angles
    // computed together share vector instructions.
    for (o, &x) in out.iter_mut().zip(&x) {
        // y holds k = round(x·2/π) in its low mantissa bits: the quadrant is
        // y's low bits, the reduction uses k = y − ROUND.
        let y = x * TWO_OVER_PI + ROUND;
        let n = y.to_bits();
        let k = y - ROUND;
        let r = (((x - k * P1) - k * P2) - k * P3) - k * P4;
        let z = r * r;
        let z2 = z * z;
        let z4 = z2 * z2;
        let s = r + (r * z) * ((S[0] + z * S[1]) + z2 * (S[2] + z * S[3]) + z4 * (S[4] + z * S[5]));
        // 1 − z/2 with its rounding error carried into the tail.
        let h = 0.5 * z;
        let w = 1.0 - h;
        let c = w
            + (((1.0 - w) - h)
                + z2 * ((C[0] + z * C[1]) + z2 * (C[2] + z * C[3]) + z4 * (C[4] + z * C[5])));
        // Quadrant n: odd swaps sin and cos; n & 2 negates sin, (n + 1) & 2 cos.
        let odd = 0u64.wrapping_sub(n & 1);
        let (sb, cb) = (s.to_bits(), c.to_bits());
        let sin = ((cb & odd) | (sb & !odd)) ^ ((n & 2) << 62);
        let cos = ((sb & odd) | (cb & !odd)) ^ ((n.wrapping_add(1) & 2) << 62);
        *o = (f64::from_bits(sin), f64::from_bits(cos));
    }
    for (o, &x) in out.iter_mut().zip(&x) {
        if !(TINY..=REDUCE_LIMIT).contains(&x.abs()) {
            *o = (x.sin(), x.cos());
        }
    }
    out
}
