/// tanh x = ±E/(E + 2) with E = expm1(2|x|); within 3 ulp of glibc's tanh
/// and several times faster. E is libm's expm1 only below 1: from there on
/// exp(y) − 1 loses nothing that matters (exp(y)/E ≤ e/(e − 1)), and glibc's
/// exp is about four times faster than its expm1. From |x| = 22 on the
/// quotient rounds to 1, and E would overflow further out.
#[inline(always)]
fn tanh(x: f64) -> f64 {
    let a = x.abs();
    // A NaN fails the test and stays NaN.
    let a = if a > 22.0 { 22.0 } else { a };
    let y = 2.0 * a;
    let e = if y < 1.0 { y.exp_m1() } else { y.exp() - 1.0 };
    (e / (e + 2.0)).copysign(x)
}

/// sinh x = ±(E + E/(E + 1))/2 with E = expm1(|x|), exp(|x|) − 1 from 1 on
/// as in `tanh`; within 3 ulp of glibc's sinh. Beyond |x| = 709 E
/// overflows before sinh does: libm.
#[inline(always)]
fn sinh(x: f64) -> f64 {
    let a = x.abs();
    if a > 709.0 {
        return x.sinh();
    }
    let e = if a < 1.0 { a.exp_m1() } else { a.exp() - 1.0 };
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
