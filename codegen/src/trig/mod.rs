//! The trigonometry of the generated code.
//!
//! sin and cos dominate the cost of a typical right-hand side (two libm
//! calls per angle, each longer than the arithmetic around it), so the
//! generated Rust and C compute the pair of an angle with one inlined kernel,
//! [`sin_cos`], written once in `sincos.rs`: the tape runs that file,
//! the Rust backend copies its tokens, and the C backend translates it
//! (with the constants read from the same file). A lone sin or cos stays
//! libm's: the kernel computes both, and costs more than libm's one.
//! [`Trig::Libm`] keeps the platform's libm for the pairs too.
//!
//! atan2 (a wrapping pathway's angles, in the rhs and in prepare) and the
//! hyperbolic functions (De Groote's curves) are kernels too, written once
//! the same way (`atan2.rs`, `hyperbolic.rs`), whatever [`Trig`] says: glibc's
//! atan2 and tanh cost several times the arithmetic they replace.

include!("sincos.rs");

mod hyperbolic {
    include!("hyperbolic.rs");

    pub(super) fn apply(f: crate::expr::Func, x: f64) -> f64 {
        match f {
            crate::expr::Func::Tanh => tanh(x),
            crate::expr::Func::Sinh => sinh(x),
            crate::expr::Func::Cosh => cosh(x),
            other => other.apply(x),
        }
    }
}

/// tanh, sinh or cosh as the generated code computes them: from libm's
/// expm1 and exp (`hyperbolic.rs`, which the Rust backend copies and the C
/// backend translates), so the tape, the Rust and the C agree bit for bit.
pub fn hyperbolic(f: crate::expr::Func, x: f64) -> f64 {
    hyperbolic::apply(f, x)
}

mod arctangent {
    include!("atan2.rs");

    pub(super) fn apply(y: f64, x: f64) -> f64 {
        atan2(y, x)
    }
}

/// atan2(y, x) as the generated code computes it (`atan2.rs`, which the Rust
/// backend copies and the C backend translates), so that the tape, the Rust
/// and the C agree bit for bit.
pub fn atan2(y: f64, x: f64) -> f64 {
    arctangent::apply(y, x)
}

/// The source of the atan2 kernel, as the Rust backend copies it.
const ATAN2_RUST: &str = include_str!("atan2.rs");

/// The tokens of the generated code's `atan2`, to become an associated
/// function (lexed, not parsed: the emitters only pass them on).
pub(crate) fn atan2_tokens() -> proc_macro2::TokenStream {
    ATAN2_RUST.parse().expect("atan2.rs lexes")
}

/// The atan2 kernel's named constants in source order, for the C backend.
pub(crate) fn atan2_constants() -> &'static [(String, Vec<f64>)] {
    static CONSTANTS: std::sync::OnceLock<Vec<(String, Vec<f64>)>> = std::sync::OnceLock::new();
    CONSTANTS.get_or_init(|| read_constants(ATAN2_RUST))
}

/// The source of the hyperbolic functions, as the Rust backend copies it.
const HYPERBOLIC_RUST: &str = include_str!("hyperbolic.rs");

/// The tokens of the generated code's `tanh`, `sinh` or `cosh` (the
/// functions of `hyperbolic.rs`), to become associated functions.
pub(crate) fn hyperbolic_tokens(f: crate::expr::Func) -> proc_macro2::TokenStream {
    let file: syn::File = syn::parse_str(HYPERBOLIC_RUST).expect("hyperbolic.rs parses");
    let item = file
        .items
        .into_iter()
        .find(|i| matches!(i, syn::Item::Fn(g) if g.sig.ident == f.name()))
        .expect("hyperbolic.rs defines tanh, sinh and cosh");
    quote::ToTokens::into_token_stream(item)
}

/// How generated code computes sin and cos.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Trig {
    /// The inlined kernel [`sin_cos`] (within 2 ulp of glibc; the default).
    #[default]
    Kernel,
    /// The platform's libm (`f64::sin_cos` in Rust, `sin`/`cos` in C).
    Libm,
}

impl Trig {
    /// The manifest's name for it.
    pub fn name(self) -> &'static str {
        match self {
            Trig::Kernel => "kernel",
            Trig::Libm => "libm",
        }
    }
}

/// sin(x) and cos(x) as the generated code computes them with
/// [`Trig::Kernel`].
pub fn sin_cos(x: f64) -> (f64, f64) {
    sincos([x])[0]
}

/// Two angles at once, as the generated code computes adjacent pairs; the
/// same bits as two calls of [`sin_cos`].
pub fn sin_cos2(x0: f64, x1: f64) -> [(f64, f64); 2] {
    sincos([x0, x1])
}

/// The kernel's source, as the Rust backend copies it.
pub(crate) const SINCOS_RUST: &str = include_str!("sincos.rs");

/// The kernel's tokens, to become an associated function of a generated
/// type (lexed, not parsed: the emitters only pass them on).
pub(crate) fn kernel_tokens() -> proc_macro2::TokenStream {
    SINCOS_RUST.parse().expect("sincos.rs lexes")
}

/// The kernel's named constants in source order: scalars and arrays, for
/// the C backend. Read once per process.
pub(crate) fn kernel_constants() -> &'static [(String, Vec<f64>)] {
    static CONSTANTS: std::sync::OnceLock<Vec<(String, Vec<f64>)>> = std::sync::OnceLock::new();
    CONSTANTS.get_or_init(|| read_constants(SINCOS_RUST))
}

fn read_constants(source: &str) -> Vec<(String, Vec<f64>)> {
    let item: syn::ImplItemFn = syn::parse_str(source).expect("a kernel's file is one function");
    let mut out = Vec::new();
    for stmt in &item.block.stmts {
        let syn::Stmt::Item(syn::Item::Const(c)) = stmt else {
            continue;
        };
        let values = match &*c.expr {
            syn::Expr::Array(a) => a.elems.iter().map(number).collect(),
            e => vec![number(e)],
        };
        out.push((c.ident.to_string(), values));
    }
    out
}

fn number(e: &syn::Expr) -> f64 {
    match e {
        syn::Expr::Lit(syn::ExprLit {
            lit: syn::Lit::Float(f),
            ..
        }) => f.base10_parse().expect("a float literal"),
        syn::Expr::Unary(syn::ExprUnary {
            op: syn::UnOp::Neg(_),
            expr,
            ..
        }) => -number(expr),
        other => panic!("kernel constants are float literals, not {other:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |a − b| in units of the last place of b.
    fn ulps(a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        let m = b.abs();
        (a - b).abs() / (f64::from_bits(m.to_bits() + 1) - m)
    }

    /// A deterministic stream of uniform numbers in [−1, 1).
    fn uniform(seed: u64) -> impl Iterator<Item = f64> {
        let mut s = seed;
        std::iter::from_fn(move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            Some(((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0)
        })
    }

    fn worst_ulps(xs: impl Iterator<Item = f64>) -> f64 {
        let mut worst = 0.0f64;
        for x in xs {
            let (s, c) = sin_cos(x);
            worst = worst.max(ulps(s, x.sin())).max(ulps(c, x.cos()));
        }
        worst
    }

    #[test]
    fn tanh_sinh_cosh_within_three_ulp_of_libm() {
        use crate::expr::Func;
        let ranges = [(3.0, 11), (1e-6, 12), (30.0, 13), (720.0, 14)];
        for (range, seed) in ranges {
            for x in uniform(seed).take(200_000).map(|u| u * range) {
                for (f, want) in [
                    (Func::Tanh, x.tanh()),
                    (Func::Sinh, x.sinh()),
                    (Func::Cosh, x.cosh()),
                ] {
                    let got = hyperbolic(f, x);
                    assert!(ulps(got, want) <= 3.0, "{f:?}({x}) = {got}, libm {want}");
                }
            }
        }
        for x in [
            0.0,
            -0.0,
            f64::INFINITY,
            -f64::INFINITY,
            5e-324,
            22.0,
            709.5,
            710.4,
            711.0,
        ] {
            for f in [Func::Tanh, Func::Sinh, Func::Cosh] {
                let want = f.apply(x);
                let libm = match f {
                    Func::Tanh => x.tanh(),
                    Func::Sinh => x.sinh(),
                    _ => x.cosh(),
                };
                assert_eq!(want.to_bits(), libm.to_bits(), "{f:?}({x})");
            }
        }
        assert!(hyperbolic(Func::Tanh, f64::NAN).is_nan());
        assert!(hyperbolic(Func::Sinh, f64::NAN).is_nan());
        assert!(hyperbolic(Func::Cosh, f64::NAN).is_nan());
    }

    #[test]
    fn kernel_within_two_ulp_of_libm_over_the_reduced_range() {
        for (range, seed) in [(0.8, 1), (3.2, 2), (100.0, 3), (1e4, 4), (823549.0, 5)] {
            let worst = worst_ulps(uniform(seed).take(400_000).map(|u| u * range));
            assert!(worst <= 2.0, "|x| < {range}: {worst} ulp");
        }
    }

    #[test]
    fn kernel_is_accurate_next_to_multiples_of_half_pi() {
        let xs = (1..200_000).flat_map(|k| {
            let x = k as f64 * std::f64::consts::FRAC_PI_2;
            let (lo, hi) = (
                f64::from_bits(x.to_bits() - 1),
                f64::from_bits(x.to_bits() + 1),
            );
            [x, lo, hi, -x]
        });
        assert!(worst_ulps(xs) <= 2.0);
    }

    #[test]
    fn kernel_keeps_small_arguments_exact_and_signed() {
        for x in [0.0, -0.0, 1e-300, -1e-300, 5e-324, 1e-9, -1e-9] {
            let (s, c) = sin_cos(x);
            assert_eq!(s.to_bits(), x.to_bits(), "sin {x:e}");
            assert_eq!(c, 1.0, "cos {x:e}");
        }
    }

    #[test]
    fn kernel_defers_to_libm_outside_its_range() {
        for x in [823549.5, -1e6, 1e300, f64::MAX] {
            assert_eq!(sin_cos(x), (x.sin(), x.cos()));
        }
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (s, c) = sin_cos(x);
            assert!(s.is_nan() && c.is_nan());
        }
    }

    #[test]
    fn two_lanes_give_the_bits_of_one() {
        let xs: Vec<f64> = uniform(9)
            .take(20_000)
            .map(|u| u * 50.0)
            .chain([0.0, 1e-9, 1e7, f64::INFINITY])
            .collect();
        for w in xs.windows(2) {
            let [a, b] = sin_cos2(w[0], w[1]);
            for (got, x) in [(a, w[0]), (b, w[1])] {
                let want = sin_cos(x);
                assert_eq!(got.0.to_bits(), want.0.to_bits(), "sin {x:e}");
                assert_eq!(got.1.to_bits(), want.1.to_bits(), "cos {x:e}");
            }
        }
    }

    #[test]
    fn atan2_within_two_ulp_of_libm_in_every_octant_and_magnitude() {
        let mut worst = 0.0f64;
        let mut exact = 0usize;
        let (mut ys, mut xs) = (uniform(21), uniform(22));
        let mut scales = uniform(23);
        for i in 0..400_000 {
            // Ratios from 1 to 1e±12 and magnitudes from 1e-300 to 1e300.
            let spread = 10f64.powf(12.0 * scales.next().unwrap());
            let size = 10f64.powf(300.0 * scales.next().unwrap());
            let (y, x) = (ys.next().unwrap(), xs.next().unwrap());
            let (y, x) = if i % 2 == 0 {
                (y * spread, x)
            } else {
                (y, x * spread)
            };
            let (y, x) = (y * size, x * size);
            let (got, want) = (atan2(y, x), y.atan2(x));
            let e = ulps(got, want);
            worst = worst.max(e);
            exact += usize::from(e == 0.0);
            assert!(e <= 2.0, "atan2({y:e}, {x:e}) = {got:e}, libm {want:e}");
        }
        // Mostly the same bits as glibc's.
        assert!(
            exact > 300_000,
            "{exact} of 400000 exact, worst {worst} ulp"
        );
    }

    #[test]
    fn atan2_at_the_reduction_points_and_the_octant_edges() {
        for t in [0.25f64, 0.75, 1.0, 0.5, 1.0 / 3.0] {
            for t in [
                t,
                f64::from_bits(t.to_bits() - 1),
                f64::from_bits(t.to_bits() + 1),
            ] {
                for (y, x) in [(t, 1.0), (1.0, t), (-t, 1.0), (t, -1.0), (-1.0, -t)] {
                    for scale in [1.0, 3e-310, 7e299] {
                        let (y, x) = (y * scale, x * scale);
                        let (got, want) = (atan2(y, x), y.atan2(x));
                        assert!(
                            ulps(got, want) <= 2.0,
                            "atan2({y:e}, {x:e}) = {got:e}, libm {want:e}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn atan2_gives_libms_bits_at_zeros_infinities_and_beyond_its_range() {
        let special = [
            0.0,
            -0.0,
            5e-324,
            -5e-324,
            1.0,
            -1.0,
            1e301,
            -1e301,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for &y in &special {
            for &x in &special {
                let (got, want) = (atan2(y, x), y.atan2(x));
                // Finite inputs inside the range are the kernel's (2 ulp);
                // the rest, and every signed zero and quadrant, libm's bits.
                assert!(
                    got.to_bits() == want.to_bits() || ulps(got, want) <= 2.0,
                    "atan2({y:e}, {x:e}) = {got:e}, libm {want:e}"
                );
                assert_eq!(
                    got.is_sign_negative(),
                    want.is_sign_negative(),
                    "atan2({y:e}, {x:e})"
                );
                if y == 0.0
                    || x.is_infinite()
                    || y.is_infinite()
                    || y.abs() > 1e301
                    || x.abs() > 1e301
                {
                    assert_eq!(got.to_bits(), want.to_bits(), "atan2({y:e}, {x:e})");
                }
            }
            assert!(atan2(y, f64::NAN).is_nan() && atan2(f64::NAN, y).is_nan());
        }
    }

    #[test]
    fn kernel_constants_are_read_from_its_source() {
        let k = kernel_constants();
        let names: Vec<&str> = k.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "REDUCE_LIMIT",
                "TINY",
                "TWO_OVER_PI",
                "ROUND",
                "P1",
                "P2",
                "P3",
                "P4",
                "S",
                "C"
            ]
        );
        assert_eq!(k[2].1, [std::f64::consts::FRAC_2_PI]);
        // The four pieces sum to π/2.
        let sum: f64 = k[4..8].iter().map(|(_, v)| v[0]).sum();
        assert_eq!(sum, std::f64::consts::FRAC_PI_2);
        assert_eq!(k[8].1.len(), 6);
        assert_eq!(k[9].1[0], 1.0 / 24.0);
        let a = atan2_constants();
        let names: Vec<&str> = a.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "LIMIT",
                "SMALL",
                "P",
                "ATAN_HALF",
                "QUARTER_PI",
                "HALF_PI",
                "PI"
            ]
        );
        assert_eq!(a[0].1, [2f64.powi(1000)]);
        assert_eq!(a[1].1, [2f64.powi(-1000)]);
        assert_eq!(a[2].1[0], -1.0 / 3.0);
        assert_eq!(a[4].1[0], std::f64::consts::FRAC_PI_4);
        assert_eq!(a[5].1[0], std::f64::consts::FRAC_PI_2);
        assert_eq!(a[6].1[0], std::f64::consts::PI);
    }
}
