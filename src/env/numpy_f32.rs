//! NumPy's float32 `sin` and `cos`, for environments whose observations numpy computes in float32.
//!
//! On x86-64 with AVX2 and FMA (and AVX-512), numpy does not call the C library for float32 sine
//! and cosine: it reduces the argument by Cody–Waite's method with a three-part π/2 and evaluates
//! short minimax polynomials with fused multiply-adds. The result is within about 1.5 ULP but is
//! not always the correctly rounded value that `f32::cos` gives, so a float32 observation of Gymnasium
//! (Acrobot's first one after a reset) is reproduced bit for bit only by the same steps, written
//! out here in scalar form. Arguments beyond the reduction's accurate range go to the C library, as
//! numpy sends them.

/// 2/π rounded to float32.
const TWO_OVER_PI: f32 = f32::from_bits(0x3f22_f983);
/// −π/2 split into three float32 parts whose sum is −π/2 to about 72 bits.
const MINUS_HALF_PI: [f32; 3] = [
    f32::from_bits(0xbfc9_0fd8),
    f32::from_bits(0xb4a8_885a),
    f32::from_bits(0xa7c2_34c4),
];
/// Adding and subtracting 1.5 · 2²³ rounds a float32 of magnitude below 2²² to an integer.
const ROUNDING_MAGIC: f32 = 12_582_912.0;
/// cos(r) ≈ 1 + r²(−1/2 + r²(c4 + r²(c6 + r² c8))) on [−π/4, π/4].
const COS_POLY: [f32; 3] = [
    f32::from_bits(0x3d2a_aa9e),
    f32::from_bits(0xbab6_036e),
    f32::from_bits(0x37cc_730b),
];
/// sin(r) ≈ r + r·r²(s3 + r²(s5 + r²(s7 + r² s9))) on [−π/4, π/4].
const SIN_POLY: [f32; 4] = [
    f32::from_bits(0xbe2a_aaab),
    f32::from_bits(0x3c08_88cd),
    f32::from_bits(0xb950_35dd),
    f32::from_bits(0x363e_9dde),
];
/// Largest magnitude the reduction handles for cosine (numpy's 71476.0625).
const COS_LIMIT: f32 = f32::from_bits(0x478b_9a08);
/// Largest magnitude the reduction handles for sine (numpy's 117435.992, as a float32).
const SIN_LIMIT: f32 = f32::from_bits(0x47e5_5dff);

/// NumPy's `np.cos` of a float32.
pub fn cos(x: f32) -> f32 {
    if x.is_nan() || x.abs() > COS_LIMIT {
        return x.cos();
    }
    quadrant_value(x, 1)
}

/// NumPy's `np.sin` of a float32.
pub fn sin(x: f32) -> f32 {
    if x.is_nan() || x.abs() > SIN_LIMIT {
        return x.sin();
    }
    quadrant_value(x, 0)
}

/// sin(x + shift · π/2), from the reduced argument and its quadrant.
fn quadrant_value(x: f32, shift: i32) -> f32 {
    let quadrant = (x * TWO_OVER_PI + ROUNDING_MAGIC) - ROUNDING_MAGIC;
    let reduced = MINUS_HALF_PI
        .iter()
        .fold(x, |acc, &part| quadrant.mul_add(part, acc));
    let r2 = reduced * reduced;
    let index = quadrant as i32 + shift;
    let value = if index & 1 == 0 {
        let odd = SIN_POLY
            .iter()
            .rev()
            .fold(0.0_f32, |acc, &c| acc.mul_add(r2, c))
            .mul_add(r2, 0.0);
        odd.mul_add(reduced, reduced)
    } else {
        let even = COS_POLY
            .iter()
            .rev()
            .fold(0.0_f32, |acc, &c| acc.mul_add(r2, c));
        even.mul_add(r2, -0.5).mul_add(r2, 1.0)
    };
    if index & 2 == 2 { 0.0 - value } else { value }
}
