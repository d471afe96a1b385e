//! The skew-symmetric matrix `S(v)`, with `S(v)·w = v × w` (the seed's §3.3).

use nalgebra::{Matrix3, Vector3};

/// `S(v)` such that `S(v)·w = v × w`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skew_is_the_cross_product() {
        let v = Vector3::new(0.3, -1.2, 2.5);
        let w = Vector3::new(-0.7, 0.4, 1.1);
        assert!((skew(&v) * w - v.cross(&w)).norm() < 1e-15);
        assert_eq!(skew(&v).transpose(), -skew(&v));
    }
}
