/// tanh x = ±E/(E + 2) with E = expm1(2|x|), through libm's expm1, which
/// is twice as fast as glibc's tanh; within 3 ulp of it. From |x| = 22 on
/// the quotient rounds to 1, and E would overflow further out.
#[inline(always)]
fn tanh(x: f64) -> f64 {
    let a = x.abs();
    // A NaN fails the test and stays NaN.
    let a = if a > 22.0 { 22.0 } else { a };
    let e = (2.0 * a).exp_m1();
    (e / (e + 2.0)).copysign(x)
}

/// sinh x = ±(E + E/(E + 1))/2 with E = expm1(|x|); within 3 ulp of
/// glibc's sinh. Beyond |x| = 709 E overflows before sinh does: libm.
#[inline(always)]
fn sinh(x: f64) -> f64 {
    let a = x.abs();
    if a > 709.0 {
        return x.sinh();
    }
    let e = a.exp_m1();
    (0.5 * (e + e / (e + 1.0))).copysign(x)
}

/// cosh x = (E + 1/E)/2 with E = exp(|x|); within 3 ulp of glibc's cosh.
/// Beyond |x| = 709 E overflows before cosh does: libm.
#[inline(always)]
fn cosh(x: f64) -> f64 {
    let a = x.abs();
    if a > 709.0 {
        return x.cosh();
    }
    let e = a.exp();
    0.5 * (e + 1.0 / e)
}
