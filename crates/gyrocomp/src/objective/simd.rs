//! Lanes of `f64` for the objective's fast path: one trait, [`Lanes`], over a plain
//! `f64` (one lane), a portable `[f64; 8]`, and, on x86-64, AVX2 (two `__m256d`) and
//! AVX-512 (one `__m512d`) registers of eight lanes (crate-private: only the kernel's
//! dispatch, after checking the CPU, may use them).
//!
//! Every operation is an IEEE-754 basic operation (add, sub, mul, div, sqrt, fused
//! multiply-add) or exact (abs, negation, compare, select), applied lane by lane, so
//! all implementations give bit-identical results: the instruction set changes the
//! speed, never a value. Explicit registers rather than autovectorised loops, because
//! the compiler was found to pair unrelated scalar chains into two-lane registers and
//! shuffle between them, at a third of the speed.

/// `N` lanes of `f64` with lane-wise IEEE operations (see the module docs).
pub trait Lanes: Copy {
    /// Lanes per value.
    const N: usize;
    /// Lane-wise mask of a comparison.
    type Mask: Copy;
    /// Every lane `x`.
    fn splat(x: f64) -> Self;
    /// Lanes from `a[..N]`.
    fn load(a: &[f64]) -> Self;
    /// Lanes into `a[..N]`.
    fn store(self, a: &mut [f64]);
    /// `self + o`.
    fn add(self, o: Self) -> Self;
    /// `self - o`.
    fn sub(self, o: Self) -> Self;
    /// `self * o`.
    fn mul(self, o: Self) -> Self;
    /// `self / o`.
    fn div(self, o: Self) -> Self;
    /// `√self`.
    fn sqrt(self) -> Self;
    /// `self * b + c`, rounded once.
    fn fma(self, b: Self, c: Self) -> Self;
    /// `self * b - c`, rounded once.
    fn fms(self, b: Self, c: Self) -> Self;
    /// `|self|`.
    fn abs(self) -> Self;
    /// `self > o` (false for NaN).
    fn gt(self, o: Self) -> Self::Mask;
    /// `self <= o` (false for NaN).
    fn le(self, o: Self) -> Self::Mask;
    /// `self == o` (false for NaN).
    fn eq(self, o: Self) -> Self::Mask;
    /// `m ? a : b`, lane by lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// `a && !b`, lane by lane.
    fn and_not(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Whether any lane of `m` is set.
    fn any(m: Self::Mask) -> bool;
    /// Whether every lane of `m` is set.
    fn all(m: Self::Mask) -> bool;
}

impl Lanes for f64 {
    const N: usize = 1;
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn load(a: &[f64]) -> Self {
        a[0]
    }
    #[inline(always)]
    fn store(self, a: &mut [f64]) {
        a[0] = self;
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self + o
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self - o
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self * o
    }
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        self / o
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn fma(self, b: Self, c: Self) -> Self {
        self.mul_add(b, c)
    }
    #[inline(always)]
    fn fms(self, b: Self, c: Self) -> Self {
        self.mul_add(b, -c)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn and_not(a: bool, b: bool) -> bool {
        a && !b
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn all(m: bool) -> bool {
        m
    }
}

/// Eight lanes in a plain array (any CPU; the reference the registers are tested
/// against).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Portable(pub [f64; 8]);

impl Portable {
    #[inline(always)]
    fn map2(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Portable(std::array::from_fn(|l| f(self.0[l], o.0[l])))
    }

    #[inline(always)]
    fn test(self, o: Self, f: impl Fn(f64, f64) -> bool) -> [bool; 8] {
        std::array::from_fn(|l| f(self.0[l], o.0[l]))
    }
}

impl Lanes for Portable {
    const N: usize = 8;
    type Mask = [bool; 8];
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Portable([x; 8])
    }
    #[inline(always)]
    fn load(a: &[f64]) -> Self {
        let mut r = [0.0; 8];
        r.copy_from_slice(&a[..8]);
        Portable(r)
    }
    #[inline(always)]
    fn store(self, a: &mut [f64]) {
        a[..8].copy_from_slice(&self.0);
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.map2(o, |a, b| a + b)
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.map2(o, |a, b| a - b)
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self.map2(o, |a, b| a * b)
    }
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        self.map2(o, |a, b| a / b)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map2(self, |a, _| a.sqrt())
    }
    #[inline(always)]
    fn fma(self, b: Self, c: Self) -> Self {
        Portable(std::array::from_fn(|l| self.0[l].mul_add(b.0[l], c.0[l])))
    }
    #[inline(always)]
    fn fms(self, b: Self, c: Self) -> Self {
        Portable(std::array::from_fn(|l| self.0[l].mul_add(b.0[l], -c.0[l])))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map2(self, |a, _| a.abs())
    }
    #[inline(always)]
    fn gt(self, o: Self) -> [bool; 8] {
        self.test(o, |a, b| a > b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> [bool; 8] {
        self.test(o, |a, b| a <= b)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> [bool; 8] {
        self.test(o, |a, b| a == b)
    }
    #[inline(always)]
    fn select(m: [bool; 8], a: Self, b: Self) -> Self {
        Portable(std::array::from_fn(|l| if m[l] { a.0[l] } else { b.0[l] }))
    }
    #[inline(always)]
    fn and_not(a: [bool; 8], b: [bool; 8]) -> [bool; 8] {
        std::array::from_fn(|l| a[l] && !b[l])
    }
    #[inline(always)]
    fn any(m: [bool; 8]) -> bool {
        m.iter().any(|&x| x)
    }
    #[inline(always)]
    fn all(m: [bool; 8]) -> bool {
        m.iter().all(|&x| x)
    }
}

// Crate-private: their safe methods execute AVX-512 / AVX2 instructions, so only the
// kernel's dispatch, after its run-time CPU check, may reach them.
#[cfg(target_arch = "x86_64")]
pub(crate) use x86::{Avx2, Avx512};

#[cfg(target_arch = "x86_64")]
mod x86 {
    //! The x86-64 registers. Their methods use intrinsics of instruction sets the
    //! crate is not compiled for: they may only run inside a function with
    //! `#[target_feature(enable = "avx512f")]` (resp. `"avx2,fma"`) into which they
    //! inline, after a run-time check of the CPU (the kernel's dispatch does both).
    use super::Lanes;
    use std::arch::x86_64::*;

    /// Eight lanes in one AVX-512 register.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx512(__m512d);

    /// Eight lanes in two AVX2 registers.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx2([__m256d; 2]);

    // SAFETY (every `unsafe` block in this impl): AVX-512F is available, by the
    // contract in the module docs; loads and stores touch `a[..8]` after a bounds
    // check.
    impl Lanes for Avx512 {
        const N: usize = 8;
        type Mask = __mmask8;
        #[inline(always)]
        fn splat(x: f64) -> Self {
            unsafe { Avx512(_mm512_set1_pd(x)) }
        }
        #[inline(always)]
        fn load(a: &[f64]) -> Self {
            let a = &a[..8];
            unsafe { Avx512(_mm512_loadu_pd(a.as_ptr())) }
        }
        #[inline(always)]
        fn store(self, a: &mut [f64]) {
            let a = &mut a[..8];
            unsafe { _mm512_storeu_pd(a.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            unsafe { Avx512(_mm512_add_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            unsafe { Avx512(_mm512_sub_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            unsafe { Avx512(_mm512_mul_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            unsafe { Avx512(_mm512_div_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            unsafe { Avx512(_mm512_sqrt_pd(self.0)) }
        }
        #[inline(always)]
        fn fma(self, b: Self, c: Self) -> Self {
            unsafe { Avx512(_mm512_fmadd_pd(self.0, b.0, c.0)) }
        }
        #[inline(always)]
        fn fms(self, b: Self, c: Self) -> Self {
            unsafe { Avx512(_mm512_fmsub_pd(self.0, b.0, c.0)) }
        }
        #[inline(always)]
        fn abs(self) -> Self {
            unsafe { Avx512(_mm512_abs_pd(self.0)) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn le(self, o: Self) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn eq(self, o: Self) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn select(m: __mmask8, a: Self, b: Self) -> Self {
            // blend takes its second operand where the mask is set
            unsafe { Avx512(_mm512_mask_blend_pd(m, b.0, a.0)) }
        }
        #[inline(always)]
        fn and_not(a: __mmask8, b: __mmask8) -> __mmask8 {
            a & !b
        }
        #[inline(always)]
        fn any(m: __mmask8) -> bool {
            m != 0
        }
        #[inline(always)]
        fn all(m: __mmask8) -> bool {
            m == 0xff
        }
    }

    /// `f` on both halves.
    #[inline(always)]
    fn both(a: [__m256d; 2], f: impl Fn(__m256d) -> __m256d) -> Avx2 {
        Avx2([f(a[0]), f(a[1])])
    }

    // SAFETY (every `unsafe` block in this impl): AVX2 and FMA are available, by the
    // contract in the module docs; loads and stores touch `a[..8]` after a bounds
    // check.
    impl Lanes for Avx2 {
        const N: usize = 8;
        type Mask = [__m256d; 2];
        #[inline(always)]
        fn splat(x: f64) -> Self {
            unsafe { Avx2([_mm256_set1_pd(x); 2]) }
        }
        #[inline(always)]
        fn load(a: &[f64]) -> Self {
            let a = &a[..8];
            unsafe {
                Avx2([
                    _mm256_loadu_pd(a.as_ptr()),
                    _mm256_loadu_pd(a.as_ptr().add(4)),
                ])
            }
        }
        #[inline(always)]
        fn store(self, a: &mut [f64]) {
            let a = &mut a[..8];
            unsafe {
                _mm256_storeu_pd(a.as_mut_ptr(), self.0[0]);
                _mm256_storeu_pd(a.as_mut_ptr().add(4), self.0[1]);
            }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            unsafe {
                Avx2([
                    _mm256_add_pd(self.0[0], o.0[0]),
                    _mm256_add_pd(self.0[1], o.0[1]),
                ])
            }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            unsafe {
                Avx2([
                    _mm256_sub_pd(self.0[0], o.0[0]),
                    _mm256_sub_pd(self.0[1], o.0[1]),
                ])
            }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            unsafe {
                Avx2([
                    _mm256_mul_pd(self.0[0], o.0[0]),
                    _mm256_mul_pd(self.0[1], o.0[1]),
                ])
            }
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            unsafe {
                Avx2([
                    _mm256_div_pd(self.0[0], o.0[0]),
                    _mm256_div_pd(self.0[1], o.0[1]),
                ])
            }
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            unsafe { both(self.0, |v| _mm256_sqrt_pd(v)) }
        }
        #[inline(always)]
        fn fma(self, b: Self, c: Self) -> Self {
            unsafe {
                Avx2([
                    _mm256_fmadd_pd(self.0[0], b.0[0], c.0[0]),
                    _mm256_fmadd_pd(self.0[1], b.0[1], c.0[1]),
                ])
            }
        }
        #[inline(always)]
        fn fms(self, b: Self, c: Self) -> Self {
            unsafe {
                Avx2([
                    _mm256_fmsub_pd(self.0[0], b.0[0], c.0[0]),
                    _mm256_fmsub_pd(self.0[1], b.0[1], c.0[1]),
                ])
            }
        }
        #[inline(always)]
        fn abs(self) -> Self {
            unsafe { both(self.0, |v| _mm256_andnot_pd(_mm256_set1_pd(-0.0), v)) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> [__m256d; 2] {
            unsafe {
                [
                    _mm256_cmp_pd::<_CMP_GT_OQ>(self.0[0], o.0[0]),
                    _mm256_cmp_pd::<_CMP_GT_OQ>(self.0[1], o.0[1]),
                ]
            }
        }
        #[inline(always)]
        fn le(self, o: Self) -> [__m256d; 2] {
            unsafe {
                [
                    _mm256_cmp_pd::<_CMP_LE_OQ>(self.0[0], o.0[0]),
                    _mm256_cmp_pd::<_CMP_LE_OQ>(self.0[1], o.0[1]),
                ]
            }
        }
        #[inline(always)]
        fn eq(self, o: Self) -> [__m256d; 2] {
            unsafe {
                [
                    _mm256_cmp_pd::<_CMP_EQ_OQ>(self.0[0], o.0[0]),
                    _mm256_cmp_pd::<_CMP_EQ_OQ>(self.0[1], o.0[1]),
                ]
            }
        }
        #[inline(always)]
        fn select(m: [__m256d; 2], a: Self, b: Self) -> Self {
            // blendv takes its second operand where the mask's sign bit is set
            unsafe {
                Avx2([
                    _mm256_blendv_pd(b.0[0], a.0[0], m[0]),
                    _mm256_blendv_pd(b.0[1], a.0[1], m[1]),
                ])
            }
        }
        #[inline(always)]
        fn and_not(a: [__m256d; 2], b: [__m256d; 2]) -> [__m256d; 2] {
            unsafe { [_mm256_andnot_pd(b[0], a[0]), _mm256_andnot_pd(b[1], a[1])] }
        }
        #[inline(always)]
        fn any(m: [__m256d; 2]) -> bool {
            unsafe { (_mm256_movemask_pd(m[0]) | _mm256_movemask_pd(m[1])) != 0 }
        }
        #[inline(always)]
        fn all(m: [__m256d; 2]) -> bool {
            unsafe { (_mm256_movemask_pd(m[0]) & _mm256_movemask_pd(m[1])) == 0xf }
        }
    }
}

/// Two registers side by side: twice the lanes, and two independent dependency chains
/// for the out-of-order core to interleave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair<V>(pub V, pub V);

impl<V: Lanes> Lanes for Pair<V> {
    const N: usize = 2 * V::N;
    type Mask = (V::Mask, V::Mask);
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Pair(V::splat(x), V::splat(x))
    }
    #[inline(always)]
    fn load(a: &[f64]) -> Self {
        Pair(V::load(a), V::load(&a[V::N..]))
    }
    #[inline(always)]
    fn store(self, a: &mut [f64]) {
        self.0.store(a);
        self.1.store(&mut a[V::N..]);
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Pair(self.0.add(o.0), self.1.add(o.1))
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Pair(self.0.sub(o.0), self.1.sub(o.1))
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Pair(self.0.mul(o.0), self.1.mul(o.1))
    }
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        Pair(self.0.div(o.0), self.1.div(o.1))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Pair(self.0.sqrt(), self.1.sqrt())
    }
    #[inline(always)]
    fn fma(self, b: Self, c: Self) -> Self {
        Pair(self.0.fma(b.0, c.0), self.1.fma(b.1, c.1))
    }
    #[inline(always)]
    fn fms(self, b: Self, c: Self) -> Self {
        Pair(self.0.fms(b.0, c.0), self.1.fms(b.1, c.1))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Pair(self.0.abs(), self.1.abs())
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self::Mask {
        (self.0.gt(o.0), self.1.gt(o.1))
    }
    #[inline(always)]
    fn le(self, o: Self) -> Self::Mask {
        (self.0.le(o.0), self.1.le(o.1))
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Self::Mask {
        (self.0.eq(o.0), self.1.eq(o.1))
    }
    #[inline(always)]
    fn select(m: Self::Mask, a: Self, b: Self) -> Self {
        Pair(V::select(m.0, a.0, b.0), V::select(m.1, a.1, b.1))
    }
    #[inline(always)]
    fn and_not(a: Self::Mask, b: Self::Mask) -> Self::Mask {
        (V::and_not(a.0, b.0), V::and_not(a.1, b.1))
    }
    #[inline(always)]
    fn any(m: Self::Mask) -> bool {
        V::any(m.0) || V::any(m.1)
    }
    #[inline(always)]
    fn all(m: Self::Mask) -> bool {
        V::all(m.0) && V::all(m.1)
    }
}
