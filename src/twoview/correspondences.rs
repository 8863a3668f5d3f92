//! Validation of point-correspondence lists before any estimation: equal lengths,
//! enough points, finite coordinates, no duplicated points, and (for the minimal
//! four-point case) no three collinear points.

use nalgebra::Vector2;

use super::error::TwoViewError;

/// Two points closer than this fraction of the mean distance to the centroid of their
/// view count as the same point.
pub const DUPLICATE_TOL: f64 = 1e-9;

/// Three points count as collinear when twice their triangle's area is below this
/// fraction of the square of its longest side (the sine of its smallest angle, up to a
/// factor of at most 2).
pub const COLLINEAR_TOL: f64 = 1e-8;

/// Check one view's list: finite coordinates, no duplicated points.
pub fn check_view(view: &'static str, points: &[Vector2<f64>]) -> Result<(), TwoViewError> {
    if let Some(index) = points
        .iter()
        .position(|p| !(p.x.is_finite() && p.y.is_finite()))
    {
        return Err(TwoViewError::NonFinite { view, index });
    }
    let n = points.len() as f64;
    let centroid = points.iter().fold(Vector2::zeros(), |a, p| a + p) / n;
    let scale = points.iter().map(|p| (p - centroid).norm()).sum::<f64>() / n;
    for first in 0..points.len() {
        for second in first + 1..points.len() {
            if (points[first] - points[second]).norm() <= DUPLICATE_TOL * scale {
                return Err(TwoViewError::DuplicatePoints {
                    view,
                    first,
                    second,
                });
            }
        }
    }
    Ok(())
}

/// Check a pair of lists: same length, at least `needed` points, then [`check_view`]
/// on both (views named "initial" and `second_view`).
pub fn check_pair(
    method: &'static str,
    needed: usize,
    p_i: &[Vector2<f64>],
    p_f: &[Vector2<f64>],
    second_view: &'static str,
) -> Result<(), TwoViewError> {
    if p_f.len() != p_i.len() {
        return Err(TwoViewError::LengthMismatch {
            view: second_view,
            expected: p_i.len(),
            got: p_f.len(),
        });
    }
    if p_i.len() < needed {
        return Err(TwoViewError::TooFewPoints {
            method,
            needed,
            got: p_i.len(),
        });
    }
    check_view("initial", p_i)?;
    check_view(second_view, p_f)
}

/// Twice the area of the triangle `(a, b, c)` divided by the square of its longest side.
pub fn flatness(a: Vector2<f64>, b: Vector2<f64>, c: Vector2<f64>) -> f64 {
    let (ab, ac, bc) = (b - a, c - a, c - b);
    let cross = (ab.x * ac.y - ab.y * ac.x).abs();
    let longest = ab
        .norm_squared()
        .max(ac.norm_squared())
        .max(bc.norm_squared());
    if longest == 0.0 {
        0.0
    } else {
        cross / longest
    }
}

/// The first triple of collinear points (flatness below [`COLLINEAR_TOL`]), if any.
pub fn collinear_triple(points: &[Vector2<f64>]) -> Option<[usize; 3]> {
    let n = points.len();
    for a in 0..n {
        for b in a + 1..n {
            for c in b + 1..n {
                if flatness(points[a], points[b], points[c]) < COLLINEAR_TOL {
                    return Some([a, b, c]);
                }
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duplicates_and_nan_are_reported() {
        let p = [
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 0.0),
            Vector2::new(0.0, 0.0),
        ];
        assert_eq!(
            check_view("goal", &p),
            Err(TwoViewError::DuplicatePoints {
                view: "goal",
                first: 0,
                second: 2
            })
        );
        let p = [Vector2::new(0.0, 0.0), Vector2::new(f64::NAN, 0.0)];
        assert_eq!(
            check_view("initial", &p),
            Err(TwoViewError::NonFinite {
                view: "initial",
                index: 1
            })
        );
    }

    #[test]
    fn collinear_triple_is_found() {
        let p = [
            Vector2::new(0.0, 0.0),
            Vector2::new(3.0, 1.0),
            Vector2::new(1.0, 2.0),
            Vector2::new(6.0, 2.0),
        ];
        assert_eq!(collinear_triple(&p), Some([0, 1, 3]));
        assert_eq!(collinear_triple(&p[..3]), None);
    }
}
