//! Forward-mode dual numbers with N derivative directions, and the [`Real`] scalar trait
//! that lets the attitude propagation run on `f64` (values) or [`Dual`] (exact Jacobians).

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A scalar the propagation can run on: `f64`, or a [`Dual`] carrying derivatives.
///
/// Invariant: every operation is the exact derivative-carrying counterpart of the `f64`
/// operation, so `value()` of a result equals the `f64` computation bit for bit.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Mul<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// A constant (zero derivatives).
    fn cst(v: f64) -> Self;
    /// The value part.
    fn value(&self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Four-quadrant arctangent `atan2(self, x)`.
    fn atan2(self, x: Self) -> Self;
    /// Whether the type carries derivatives (`false` for `f64`).
    const CARRIES_DERIVATIVES: bool;
    /// The quantity of value `v` whose derivative is `Σ_m grad[m] d(args[m])`: the chain
    /// rule through a function whose value and gradient in `args` were computed apart
    /// (a tangent-linear pass). For `f64`, `v`.
    fn with_gradient(v: f64, grad: &[f64], args: &[Self]) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn cst(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn value(&self) -> f64 {
        *self
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn sin(self) -> Self {
        f64::sin(self)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    const CARRIES_DERIVATIVES: bool = false;
    #[inline(always)]
    fn with_gradient(v: f64, _grad: &[f64], _args: &[Self]) -> Self {
        v
    }
}

/// A dual number `v + sum_k d[k] eps_k` (first-order forward-mode derivatives along N
/// directions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize> {
    /// Value.
    pub v: f64,
    /// Partial derivatives along the N seed directions.
    pub d: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// The variable number `k` with value `v` (derivative 1 along direction k).
    pub fn var(v: f64, k: usize) -> Self {
        let mut d = [0.0; N];
        d[k] = 1.0;
        Self { v, d }
    }
    #[inline(always)]
    fn chain(self, v: f64, dv: f64) -> Self {
        let mut d = self.d;
        for x in d.iter_mut() {
            *x *= dv;
        }
        Self { v, d }
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        let mut d = self.d;
        for (a, b) in d.iter_mut().zip(o.d.iter()) {
            *a += b;
        }
        Self { v: self.v + o.v, d }
    }
}
impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        let mut d = self.d;
        for (a, b) in d.iter_mut().zip(o.d.iter()) {
            *a -= b;
        }
        Self { v: self.v - o.v, d }
    }
}
impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    #[inline(always)]
    // the product rule: d(uv) = u' v + u v' (the `+` is intended)
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn mul(self, o: Self) -> Self {
        // (loops, not `array::from_fn`, whose inner function the inliner may leave out
        // of a long caller: every product then went through memory)
        let mut d = [0.0; N];
        for ((x, a), b) in d.iter_mut().zip(&self.d).zip(&o.d) {
            *x = a * o.v + self.v * b;
        }
        Self { v: self.v * o.v, d }
    }
}
impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.v;
        let v = self.v / o.v;
        let mut d = [0.0; N];
        for ((x, a), b) in d.iter_mut().zip(&self.d).zip(&o.d) {
            *x = (a - v * b) * inv;
        }
        Self { v, d }
    }
}
impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.chain(-self.v, -1.0)
    }
}
impl<const N: usize> Add<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: f64) -> Self {
        Self {
            v: self.v + o,
            d: self.d,
        }
    }
}
impl<const N: usize> Mul<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: f64) -> Self {
        self.chain(self.v * o, o)
    }
}
impl<const N: usize> AddAssign for Dual<N> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<const N: usize> SubAssign for Dual<N> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl<const N: usize> MulAssign for Dual<N> {
    #[inline(always)]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}

impl<const N: usize> Real for Dual<N> {
    #[inline(always)]
    fn cst(v: f64) -> Self {
        Self { v, d: [0.0; N] }
    }
    #[inline(always)]
    fn value(&self) -> f64 {
        self.v
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        // d sqrt = 1/(2 sqrt); at 0 the derivative is undefined: use 0 (callers guard).
        let ds = if s > 0.0 { 0.5 / s } else { 0.0 };
        self.chain(s, ds)
    }
    #[inline(always)]
    fn sin(self) -> Self {
        self.chain(self.v.sin(), self.v.cos())
    }
    #[inline(always)]
    fn cos(self) -> Self {
        self.chain(self.v.cos(), -self.v.sin())
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        let v = self.v.atan2(x.v);
        let r2 = self.v * self.v + x.v * x.v;
        let mut d = [0.0; N];
        if r2 > 0.0 {
            for ((y, a), b) in d.iter_mut().zip(&self.d).zip(&x.d) {
                *y = (x.v * a - self.v * b) / r2;
            }
        }
        Self { v, d }
    }
    const CARRIES_DERIVATIVES: bool = true;
    #[inline(always)]
    fn with_gradient(v: f64, grad: &[f64], args: &[Self]) -> Self {
        let mut d = [0.0; N];
        for (g, a) in grad.iter().zip(args) {
            for (x, da) in d.iter_mut().zip(&a.d) {
                *x += g * da;
            }
        }
        Self { v, d }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f<T: Real>(x: T, y: T) -> T {
        (x * y + x.sin()).sqrt() * y.cos() + (y / x).atan2(x - y * 0.5) + (-x) * 3.0 + 1.0
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let (x0, y0) = (0.7, 1.3);
        let r = f(Dual::<2>::var(x0, 0), Dual::<2>::var(y0, 1));
        assert_eq!(r.v, f(x0, y0));
        let h = 1e-6;
        let dx = (f(x0 + h, y0) - f(x0 - h, y0)) / (2.0 * h);
        let dy = (f(x0, y0 + h) - f(x0, y0 - h)) / (2.0 * h);
        assert!((r.d[0] - dx).abs() < 1e-8, "{} vs {}", r.d[0], dx);
        assert!((r.d[1] - dy).abs() < 1e-8, "{} vs {}", r.d[1], dy);
    }
}
