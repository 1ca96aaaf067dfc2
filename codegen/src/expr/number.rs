//! Numbers in expressions: exact rationals while they fit, f64 otherwise.
//!
//! Integer literals in a model stay exact (`k/2` is `k·(1/2)`, not `k·0.5`),
//! so that canonical forms can cancel them; a rational that would overflow
//! `i64` degrades to an f64 rather than failing.

use std::cmp::Ordering;
use std::fmt;

/// An exact rational `num/den` with `den > 0` and `gcd(num, den) = 1`.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub struct Rational {
    num: i64,
    den: i64,
}

fn gcd(mut a: i128, mut b: i128) -> i128 {
    a = a.abs();
    b = b.abs();
    while b != 0 {
        let t = a % b;
        a = b;
        b = t;
    }
    a
}

impl Rational {
    pub const ZERO: Rational = Rational { num: 0, den: 1 };
    pub const ONE: Rational = Rational { num: 1, den: 1 };
    pub const MINUS_ONE: Rational = Rational { num: -1, den: 1 };
    pub const HALF: Rational = Rational { num: 1, den: 2 };

    /// The integer `n`; i64::MIN (whose magnitude is no i64) is clamped to
    /// −i64::MAX, and callers that can meet it go through [`Rational::new`].
    pub fn integer(n: i64) -> Rational {
        Rational {
            num: n.max(-i64::MAX),
            den: 1,
        }
    }

    /// `num/den` reduced; `None` when `den == 0` or the result leaves i64.
    pub fn new(num: i128, den: i128) -> Option<Rational> {
        if den == 0 {
            return None;
        }
        let g = gcd(num, den).max(1);
        let (mut n, mut d) = (num / g, den / g);
        if d < 0 {
            n = -n;
            d = -d;
        }
        // i64::MIN is left out so that negating or taking the magnitude of
        // a numerator can never overflow.
        if n == i64::MIN as i128 {
            return None;
        }
        Some(Rational {
            num: i64::try_from(n).ok()?,
            den: i64::try_from(d).ok()?,
        })
    }

    pub fn numer(self) -> i64 {
        self.num
    }
    pub fn denom(self) -> i64 {
        self.den
    }
    pub fn is_integer(self) -> bool {
        self.den == 1
    }
    pub fn is_zero(self) -> bool {
        self.num == 0
    }
    pub fn is_one(self) -> bool {
        self.num == 1 && self.den == 1
    }
    pub fn is_negative(self) -> bool {
        self.num < 0
    }
    pub fn to_f64(self) -> f64 {
        self.num as f64 / self.den as f64
    }

    pub fn checked_add(self, o: Rational) -> Option<Rational> {
        Rational::new(
            self.num as i128 * o.den as i128 + o.num as i128 * self.den as i128,
            self.den as i128 * o.den as i128,
        )
    }
    pub fn checked_mul(self, o: Rational) -> Option<Rational> {
        Rational::new(
            self.num as i128 * o.num as i128,
            self.den as i128 * o.den as i128,
        )
    }
    pub fn negated(self) -> Rational {
        Rational {
            num: -self.num,
            den: self.den,
        }
    }
    pub fn recip(self) -> Option<Rational> {
        Rational::new(self.den as i128, self.num as i128)
    }
    /// `self^e` for an integer exponent; `None` on overflow or `0^negative`.
    pub fn powi(self, e: i64) -> Option<Rational> {
        if e < 0 {
            return self.recip()?.powi(e.checked_neg()?);
        }
        let mut acc = Rational::ONE;
        let mut base = self;
        let mut e = e as u64;
        while e > 0 {
            if e & 1 == 1 {
                acc = acc.checked_mul(base)?;
            }
            e >>= 1;
            if e > 0 {
                base = base.checked_mul(base)?;
            }
        }
        Some(acc)
    }
    /// The exact `den`-th root when it is rational (`sqrt(4/9) = 2/3`).
    pub fn root(self, n: i64) -> Option<Rational> {
        if n <= 0 || (self.num < 0 && n % 2 == 0) {
            return None;
        }
        let r = |x: i64| -> Option<i64> {
            let neg = x < 0;
            let a = x.unsigned_abs() as f64;
            let guess = a.powf(1.0 / n as f64).round() as i64;
            for c in [guess - 1, guess, guess + 1] {
                if c >= 0 && (c as i128).checked_pow(n as u32) == Some(x.unsigned_abs() as i128) {
                    return Some(if neg { -c } else { c });
                }
            }
            None
        };
        Some(Rational {
            num: r(self.num)?,
            den: r(self.den)?,
        })
    }
}

impl fmt::Display for Rational {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.den == 1 {
            write!(f, "{}", self.num)
        } else {
            write!(f, "{}/{}", self.num, self.den)
        }
    }
}

/// A numeric value: exact when possible.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Num {
    Rat(Rational),
    Float(f64),
}

impl Num {
    pub fn to_f64(self) -> f64 {
        match self {
            Num::Rat(r) => r.to_f64(),
            Num::Float(x) => x,
        }
    }
    pub fn is_zero(self) -> bool {
        match self {
            Num::Rat(r) => r.is_zero(),
            Num::Float(x) => x == 0.0,
        }
    }
    pub fn is_one(self) -> bool {
        match self {
            Num::Rat(r) => r.is_one(),
            Num::Float(x) => x == 1.0,
        }
    }
    pub fn is_negative(self) -> bool {
        self.to_f64() < 0.0
    }
    pub fn plus(self, o: Num) -> Num {
        match (self, o) {
            (Num::Rat(a), Num::Rat(b)) => match a.checked_add(b) {
                Some(r) => Num::Rat(r),
                None => Num::Float(a.to_f64() + b.to_f64()),
            },
            _ => Num::Float(self.to_f64() + o.to_f64()),
        }
    }
    pub fn times(self, o: Num) -> Num {
        match (self, o) {
            (Num::Rat(a), Num::Rat(b)) => match a.checked_mul(b) {
                Some(r) => Num::Rat(r),
                None => Num::Float(a.to_f64() * b.to_f64()),
            },
            _ => Num::Float(self.to_f64() * o.to_f64()),
        }
    }
    pub fn cmp_value(self, o: Num) -> Ordering {
        self.to_f64().total_cmp(&o.to_f64())
    }
}
