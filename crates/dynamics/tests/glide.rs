//! The glide model against Graver's published Slocum trim and against the force balance of
//! the paper's appendix.

use glidewright_dynamics::*;

/// Graver and Leonard's Slocum glide, 25 deg down at 0.30 m/s: the AoA where
/// tan(25 deg) = D/L (a quadratic in it) and the net weight that balances 0.30 m/s.
fn slocum_trim() -> Trim {
    let h = Graver::slocum();
    let b = h.k_l * 25f64.to_radians().tan();
    let aoa = (b - (b * b - 4.0 * h.k_d * h.k_d0).sqrt()) / (2.0 * h.k_d);
    let loads = h.per_speed_squared(aoa);
    let net = loads.lift.hypot(loads.drag) * 0.09 / G;
    trim(&Glider::slocum(), &h, aoa.to_degrees(), net).unwrap()
}

#[test]
fn slocum_trim_matches_graver() {
    let t = slocum_trim();
    // Graver's published steady state: AoA 2.0 deg, net weight 0.047 kg (ballast 1.047 kg),
    // pitch -23 deg, shifter 1.98 cm forward.
    assert!((t.aoa_deg - 2.0).abs() < 0.05, "{t:?}");
    assert!((t.net_weight - 0.047).abs() < 0.0006, "{t:?}");
    assert!((t.glide_angle_deg + 25.0).abs() < 1e-9, "{t:?}");
    assert!((t.speed - 0.30).abs() < 1e-9, "{t:?}");
    assert!((t.shifter - 0.0198).abs() < 0.0002, "{t:?}");
    assert!((t.pitch_deg + 23.0).abs() < 0.05, "{t:?}");
}

fn run_from_rest(glider: &Glider, hydro: &dyn Hydrodynamics, t: &Trim, duration: f64, dt: f64) -> Simulation {
    let options = SimOptions { duration, dt, ..SimOptions::default() };
    let start = State::at_rest(10.0, 0.0, t.shifter, t.ballast);
    let hold = Controls { shifter: t.shifter, ballast: t.ballast };
    simulate(glider, hydro, start, &options, |_| Some(hold))
}

#[test]
fn slocum_settles_from_rest_into_the_published_glide() {
    let t = slocum_trim();
    let run = run_from_rest(&Glider::slocum(), &Graver::slocum(), &t, 600.0, 0.02);
    let s = run.steady;
    assert!(s.settled, "{s:?}");
    assert!((s.glide_angle_deg + 25.0).abs() < 0.25, "{s:?}");
    assert!((s.speed - 0.30).abs() / 0.30 < 0.01, "{s:?}");
    assert!((s.aoa_deg - t.aoa_deg).abs() < 0.05, "{s:?}");
    // It starts at rest and level.
    assert_eq!(run.samples[0].speed, 0.0);
    assert_eq!(run.samples[0].pitch_deg, 0.0);
}

#[test]
fn halving_the_step_changes_nothing() {
    let t = slocum_trim();
    let coarse = run_from_rest(&Glider::slocum(), &Graver::slocum(), &t, 100.0, 0.02);
    let fine = run_from_rest(&Glider::slocum(), &Graver::slocum(), &t, 100.0, 0.01);
    let (a, b) = (coarse.samples.last().unwrap(), fine.samples.last().unwrap());
    assert!((a.depth - b.depth).abs() < 1e-6, "{a:?} {b:?}");
    assert!((a.pitch_deg - b.pitch_deg).abs() < 1e-6);
}

/// A small Glidewright-sized hull with coefficients of the kind the surrogate gives.
fn table_glider() -> (Glider, CoefficientTable) {
    let glider = Glider::for_hull(0.012, 1.1, 1025.0, &Hardware::default());
    let aoa_deg: Vec<f64> = (-30..=30).step_by(5).map(f64::from).collect();
    let cl = aoa_deg.iter().map(|a| 0.03 * a).collect();
    let cd = aoa_deg.iter().map(|a| 0.06 + 0.0004 * a * a).collect();
    let cm = aoa_deg.iter().map(|a| -0.002 * a).collect();
    let table = CoefficientTable {
        aoa_deg,
        cd,
        cl,
        cm,
        rho: 1025.0,
        area: 0.012f64.powf(2.0 / 3.0),
        length: 1.1,
        moment_centre: [0.01, 0.0],
        pitch_damping: 0.5,
    };
    table.validate().unwrap();
    (glider, table)
}

#[test]
fn steady_glides_match_the_appendix_force_balance() {
    let (glider, table) = table_glider();
    for (aoa, net) in [(4.0, 0.05), (9.0, 0.05), (15.0, 0.03), (-8.0, -0.04)] {
        let t = trim(&glider, &table, aoa, net).unwrap();
        let run = run_from_rest(&glider, &table, &t, 900.0, 0.02);
        let s = run.steady;
        assert!(s.settled, "{aoa}: {s:?}");
        let (cd, cl, _) = table.coefficients(s.aoa_deg);
        // tan(theta) = Cd / Cl: the path angle's magnitude within 1 %.
        let theta = (cd / cl).abs().atan().to_degrees();
        assert!((s.glide_angle_deg.abs() - theta).abs() / theta < 0.01, "{aoa}: {} vs {theta}", s.glide_angle_deg);
        // v^2 = dm g / (1/2 rho A sqrt(cd^2 + cl^2)).
        let v = (net.abs() * G / (0.5 * table.rho * table.area * cd.hypot(cl))).sqrt();
        assert!((s.speed - v).abs() / v < 0.01, "{aoa}: {} vs {v}", s.speed);
        assert!((s.aoa_deg - aoa).abs() < 0.1, "{aoa}: {s:?}");
        // Rising glides go up, sinking ones down, both forward.
        assert!(s.vx > 0.0 && s.vz.signum() == -net.signum(), "{s:?}");

        // The classroom's force balance: lift and drag in the ratio of the coefficients at the
        // trim's angle, together as large as the net weight that drives them.
        let f = t.forces();
        let (cd, cl, _) = table.coefficients(t.aoa_deg);
        assert!((f.drag_over_lift - (cd / cl).abs()).abs() < 1e-9 * f.drag_over_lift, "{aoa}: {f:?}");
        assert!((f.lift_n.hypot(f.drag_n) - net.abs() * G).abs() < 1e-9, "{aoa}: {f:?}");
        assert_eq!((f.sinks, f.descends, f.tail_first), (net > 0.0, net > 0.0, false), "{aoa}: {f:?}");
        assert!((f.lift_over_drag * f.drag_over_lift - 1.0).abs() < 1e-12);
    }
    // Heavier than the water at a negative angle: the balance flies it tail first.
    let backwards = trim(&glider, &table, -8.0, 0.04).unwrap().forces();
    assert!(backwards.tail_first && backwards.sinks, "{backwards:?}");
}

#[test]
fn out_of_reach_trims_are_clear_errors() {
    let (glider, table) = table_glider();
    let e = trim(&glider, &table, 9.0, 5.0).unwrap_err();
    assert!(matches!(e, TrimError::Ballast { .. }), "{e}");
    assert!(matches!(trim(&glider, &table, 9.0, f64::NAN), Err(TrimError::NetWeight(_))));
    assert!(matches!(trim(&glider, &table, f64::NAN, 0.05), Err(TrimError::Aoa(_))));
    let mut strong = table.clone();
    strong.cm = strong.cm.iter().map(|c| c * 200.0).collect();
    let e = trim(&glider, &strong, 20.0, 0.05).unwrap_err();
    assert!(e.to_string().contains("beyond its travel"), "{e}");
}

#[test]
fn malformed_tables_are_refused() {
    let (_, table) = table_glider();
    let mut short = table.clone();
    short.cd.pop();
    assert!(matches!(short.validate(), Err(TableError::Shape)));
    let mut nan = table.clone();
    nan.cl[3] = f64::NAN;
    assert!(matches!(nan.validate(), Err(TableError::Values)));
    let mut unordered = table;
    unordered.aoa_deg.swap(0, 1);
    assert!(matches!(unordered.validate(), Err(TableError::Values)));
}

#[test]
fn dive_cycles_cost_what_the_appendix_says() {
    let (glider, table) = table_glider();
    let plan = DivePlan { depth: 30.0, surface: 2.0, cycles: 3, aoa_deg: 9.0, net_weight: 0.05 };
    let r = dive(&glider, &table, &plan, &SimOptions { duration: 20000.0, ..SimOptions::default() }).unwrap();
    assert_eq!(r.cycles_done, 3);
    assert!(r.distance_m > 0.0);
    let depth_max = r.simulation.samples.iter().map(|s| s.depth).fold(0.0, f64::max);
    assert!(depth_max > 30.0 && depth_max < 40.0, "{depth_max}");
    // Pumping at 30 m and transients make the simulated figure differ from the appendix's
    // ideal one, but by tens of percent, not factors.
    let ratio = r.energy_per_km_j / r.appendix_energy_per_km_j;
    assert!(ratio > 0.8 && ratio < 1.6, "{ratio}: {} vs {}", r.energy_per_km_j, r.appendix_energy_per_km_j);
}
