//! Box bounds as a smooth transformation of the search space into the box (pycma's default
//! `BoundTransform`, its `BoxConstraintsLinQuadTransformation`).
//!
//! CMA-ES samples and adapts in unbounded "genotype" space; every point it hands out is the
//! transform of a genotype, so it lies in the box, and the caller evaluates exactly that point.
//! Per coordinate the transform is the identity in the interior, quadratic within a margin of each
//! bound (so it is C^1 and its slope is zero exactly on the bound: an optimum on a bound is reached
//! exactly, and linearly fast), and mirrored and periodic beyond. Unlike clamping plus a penalty it
//! has no penalty weight to tune and leaves no point of the box unreachable or over-weighted.
//! An infinite bound leaves that side of the coordinate free.

/// Per-coordinate bounds with the margins of the quadratic pieces.
#[derive(Clone, Debug)]
pub(crate) struct BoxTransform {
    lower: Vec<f64>,
    upper: Vec<f64>,
    margin_lower: Vec<f64>,
    margin_upper: Vec<f64>,
}

/// pycma's `margin_width2`: a twentieth of the bound's magnitude (at least 1), at most half the box.
fn margin(bound: f64, width: f64) -> f64 {
    if bound.is_finite() {
        (width / 2.0).min(bound.abs().max(1.0) / 20.0)
    } else {
        1.0 // unused: an infinite bound has no quadratic piece
    }
}

impl BoxTransform {
    /// Bounds already checked by the caller: equal lengths, `lower[i] < upper[i]`.
    pub(crate) fn new(lower: &[f64], upper: &[f64]) -> Self {
        let width: Vec<f64> = lower.iter().zip(upper).map(|(l, u)| u - l).collect();
        BoxTransform {
            margin_lower: lower.iter().zip(&width).map(|(&l, &w)| margin(l, w)).collect(),
            margin_upper: upper.iter().zip(&width).map(|(&u, &w)| margin(u, w)).collect(),
            lower: lower.to_vec(),
            upper: upper.to_vec(),
        }
    }

    /// The point of the box that the genotype `x` stands for.
    pub(crate) fn to_box(&self, x: &[f64]) -> Vec<f64> {
        x.iter().enumerate().map(|(i, &xi)| self.to_box_coordinate(i, xi)).collect()
    }

    /// A genotype that maps to `y` (clamped into the box first): the one in `[lb - al, ub + au]`.
    pub(crate) fn genotype_of(&self, y: &[f64]) -> Vec<f64> {
        y.iter().enumerate().map(|(i, &yi)| self.genotype_coordinate(i, yi)).collect()
    }

    fn to_box_coordinate(&self, i: usize, x: f64) -> f64 {
        let (lb, ub, al, au) = (self.lower[i], self.upper[i], self.margin_lower[i], self.margin_upper[i]);
        // Fold x into the invertible domain [lb - al, ub + au] by mirroring at its ends (which is
        // periodic when both ends are finite), so the transform stays continuous everywhere.
        let start = lb - al;
        let end = ub + au;
        let x = if lb.is_finite() && ub.is_finite() {
            let half_period = end - start;
            let t = (x - start).rem_euclid(2.0 * half_period);
            start + if t > half_period { 2.0 * half_period - t } else { t }
        } else if lb.is_finite() && x < start {
            2.0 * start - x
        } else if ub.is_finite() && x > end {
            2.0 * end - x
        } else {
            x
        };
        let y = if x < lb + al {
            lb + (x - start) * (x - start) / (4.0 * al)
        } else if x > ub - au {
            ub - (x - end) * (x - end) / (4.0 * au)
        } else {
            x
        };
        y.clamp(lb, ub) // rounding only
    }

    fn genotype_coordinate(&self, i: usize, y: f64) -> f64 {
        let (lb, ub, al, au) = (self.lower[i], self.upper[i], self.margin_lower[i], self.margin_upper[i]);
        let y = y.clamp(lb, ub);
        if y < lb + al {
            lb - al + 2.0 * (al * (y - lb)).sqrt()
        } else if y > ub - au {
            ub + au - 2.0 * (au * (ub - y)).sqrt()
        } else {
            y
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_inside_and_exact_on_the_bounds() {
        let t = BoxTransform::new(&[0.0, -5.0], &[1.0, 5.0]);
        assert_eq!(t.to_box(&[0.5, 2.0]), vec![0.5, 2.0]);
        // the bound is the image of lb - al, where the slope is zero
        assert_eq!(t.to_box(&[-0.05, -5.25]), vec![0.0, -5.0]);
        assert_eq!(t.to_box(&[1.05, 5.25]), vec![1.0, 5.0]);
    }

    #[test]
    fn continuous_and_inside_everywhere() {
        let t = BoxTransform::new(&[0.0, -1.0, 2.0], &[1.0, f64::INFINITY, 2.001]);
        let mut previous = t.to_box(&[-30.0; 3]);
        for k in 1..=600_000 {
            let x = -30.0 + k as f64 * 1e-4;
            let y = t.to_box(&[x; 3]);
            for i in 0..3 {
                assert!(y[i] >= t.lower[i] && y[i] <= t.upper[i], "x = {x}: {y:?}");
                assert!((y[i] - previous[i]).abs() <= 1.01e-4, "jump at x = {x}, coordinate {i}");
            }
            previous = y;
        }
    }

    #[test]
    fn genotype_of_inverts_to_box() {
        let t = BoxTransform::new(&[0.0, -1.0, f64::NEG_INFINITY], &[1.0, f64::INFINITY, 3.0]);
        for y in [[0.0, -1.0, 3.0], [0.01, -0.99, 2.99], [0.5, 10.0, -100.0], [1.0, 1e6, 2.9]] {
            let back = t.to_box(&t.genotype_of(&y));
            for i in 0..3 {
                assert!((back[i] - y[i]).abs() < 1e-12, "{y:?} -> {back:?}");
            }
        }
    }
}
