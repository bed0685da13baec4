//! Standard test functions (as in pycma's `cma.ff`), each with its minimum 0: for the tests, the
//! pycma comparison (`examples/benchmark.rs`) and demos.

/// `sum x_i^2`; minimum at 0.
pub fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

/// `sum 10^(6 i / (n - 1)) x_i^2`: an axis-parallel ellipsoid with condition number 1e6 (pycma's
/// `elli`); minimum at 0.
pub fn ellipsoid(x: &[f64]) -> f64 {
    let n = x.len();
    if n == 1 {
        return x[0] * x[0];
    }
    x.iter().enumerate().map(|(i, v)| 10f64.powf(6.0 * i as f64 / (n - 1) as f64) * v * v).sum()
}

/// `sum 100 (x_{i+1} - x_i^2)^2 + (1 - x_i)^2`; minimum at (1, ..., 1).
pub fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2).map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2)).sum()
}

/// `10 n + sum x_i^2 - 10 cos(2 pi x_i)`: highly multimodal; global minimum at 0.
pub fn rastrigin(x: &[f64]) -> f64 {
    10.0 * x.len() as f64 + x.iter().map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos()).sum::<f64>()
}

/// The functions above by name (`sphere`, `ellipsoid`, `rosenbrock`, `rastrigin`).
pub fn by_name(name: &str) -> Option<fn(&[f64]) -> f64> {
    match name {
        "sphere" => Some(sphere),
        "ellipsoid" => Some(ellipsoid),
        "rosenbrock" => Some(rosenbrock),
        "rastrigin" => Some(rastrigin),
        _ => None,
    }
}
