//! `glidewright simulate`: fly a design (or Graver's Slocum) from rest into its steady glide,
//! or through dive cycles.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use glidewright_design::glider_for_design;
use glidewright_dynamics::{
    dive, glide_from_rest, DivePlan, Glider, Graver, Hardware, Hydrodynamics, SimOptions, Steady, Trim,
    SEAWATER_DENSITY,
};
use glidewright_hull::ShapeSpace;
use serde_json::{json, Value};

/// Options of `glidewright simulate`.
#[derive(clap::Args)]
pub struct SimulateArgs {
    /// Design file to fly (its hull through the surrogate in --model).
    #[arg(long, required_unless_present = "hydro")]
    design: Option<PathBuf>,
    /// `graver`: Graver and Leonard's Slocum glider and coefficients instead of a design.
    #[arg(long, conflicts_with = "design")]
    hydro: Option<String>,
    /// Target angle of attack (deg); the trim solves the shifter for it.
    #[arg(long, allow_hyphen_values = true)]
    aoa: f64,
    /// Net weight (kg, negative to rise); default 0.05 for designs, Graver's 0.047 for Slocum.
    #[arg(long, allow_hyphen_values = true)]
    net_weight: Option<f64>,
    /// Length of the run (s).
    #[arg(long, default_value_t = 300.0)]
    duration: f64,
    /// RK4 step (s).
    #[arg(long, default_value_t = 0.02)]
    dt: f64,
    /// Time between printed samples (s).
    #[arg(long, default_value_t = 1.0)]
    sample_interval: f64,
    /// Buoyancy-engine efficiency (the appendix's eta_g).
    #[arg(long, default_value_t = 0.5)]
    pump_efficiency: f64,
    /// Fly dive cycles to this depth (m) instead of one glide from rest.
    #[arg(long)]
    dive_depth: Option<f64>,
    /// Number of dive cycles.
    #[arg(long, default_value_t = 3)]
    cycles: usize,
    /// Folder of the surrogate.
    #[arg(long, default_value = "models")]
    model: PathBuf,
    /// Print JSON (time series and summary).
    #[arg(long)]
    json: bool,
}

/// The glider, its hydrodynamics, the net weight by default, and where the coefficients
/// came from.
struct Vehicle {
    glider: Glider,
    hydro: Box<dyn Hydrodynamics>,
    default_net_weight: f64,
    /// Whether an AoA lies in the range the coefficients were sampled over.
    covers: Box<dyn Fn(f64) -> bool>,
    /// Coefficients at an AoA (deg), reported with the steady glide.
    coefficients: Box<dyn Fn(f64) -> (f64, f64)>,
    source: Value,
}

fn vehicle(a: &SimulateArgs) -> Result<Vehicle> {
    if let Some(h) = &a.hydro {
        if h != "graver" {
            bail!("--hydro must be `graver` (or leave it out and give --design), not '{h}'");
        }
        let graver = Graver::slocum();
        return Ok(Vehicle {
            glider: Glider::slocum(),
            hydro: Box::new(graver),
            default_net_weight: 0.047,
            covers: Box::new(|_| true),
            // Graver's loads are dimensional; as coefficients on 1 m^2 they compare in ratio.
            coefficients: Box::new(move |aoa| {
                let l = graver.per_speed_squared(aoa.to_radians());
                (l.drag / (0.5 * SEAWATER_DENSITY), l.lift / (0.5 * SEAWATER_DENSITY))
            }),
            source: json!({"hydro": "graver", "glider": "Slocum (Leonard & Graver 2001)", "reference_area_m2": 1.0}),
        });
    }
    let path = a.design.as_deref().expect("clap requires --design without --hydro");
    let design = crate::shapes::read_design(path)?;
    let surrogate = crate::surrogate::load(&a.model)?;
    let fly =
        glider_for_design(&ShapeSpace::default(), &surrogate, &design.params, SEAWATER_DENSITY, &Hardware::default())
            .with_context(|| format!("{} cannot fly", path.display()))?;
    let table = fly.table.clone();
    let table2 = fly.table.clone();
    Ok(Vehicle {
        glider: fly.glider,
        hydro: Box::new(fly.table),
        default_net_weight: 0.05,
        covers: Box::new(move |aoa| table.covers(aoa)),
        coefficients: Box::new(move |aoa| {
            let (cd, cl, _) = table2.coefficients(aoa);
            (cd, cl)
        }),
        source: json!({
            "hydro": "surrogate", "design": path.display().to_string(), "model": a.model.display().to_string(),
            "data_set": surrogate.meta.training.dataset_fnv64,
            "assumptions": "added mass and inertia of the equivalent prolate spheroid; pitch damping 0.5 (not from CFD); coefficients at the data set's Reynolds number",
        }),
    })
}

/// The smallest and largest RK4 steps (s), and the most steps in one run.
const MIN_DT: f64 = 1e-4;
const MAX_DT: f64 = 0.1;
const MAX_STEPS: f64 = 1e7;

pub fn run(a: &SimulateArgs) -> Result<()> {
    for (name, v) in
        [("--aoa", a.aoa), ("--duration", a.duration), ("--dt", a.dt), ("--pump-efficiency", a.pump_efficiency)]
    {
        if !v.is_finite() {
            bail!("{name} must be a finite number");
        }
    }
    if a.dt <= 0.0 || a.duration <= 0.0 || a.pump_efficiency <= 0.0 {
        bail!("--dt, --duration and --pump-efficiency must be positive");
    }
    // RK4 on the glider's stiffest mode (the pitch oscillation, a period of seconds) is
    // accurate well below 0.1 s; the step count bounds the time and memory of a run.
    if !(MIN_DT..=MAX_DT).contains(&a.dt) {
        return Err(crate::usage(format!("--dt must be {MIN_DT} to {MAX_DT} s, not {}", a.dt)));
    }
    if a.duration / a.dt > MAX_STEPS {
        return Err(crate::usage(format!(
            "--duration {} at --dt {} is {:.1e} steps; a run takes at most {MAX_STEPS:.0e}",
            a.duration,
            a.dt,
            a.duration / a.dt
        )));
    }
    if !(a.sample_interval.is_finite() && a.sample_interval >= a.dt) {
        return Err(crate::usage(format!(
            "--sample-interval must be a number of seconds >= --dt, not {}",
            a.sample_interval
        )));
    }
    let v = vehicle(a)?;
    let net = a.net_weight.unwrap_or(v.default_net_weight);
    let options = SimOptions {
        dt: a.dt,
        sample_interval: a.sample_interval,
        duration: a.duration,
        pump_efficiency: a.pump_efficiency,
    };
    if let Some(depth) = a.dive_depth {
        let plan = DivePlan { depth, surface: 2.0, cycles: a.cycles, aoa_deg: a.aoa, net_weight: net };
        let r = dive(&v.glider, v.hydro.as_ref(), &plan, &options)?;
        if a.json {
            println!("{}", serde_json::to_string(&json!({"source": v.source, "dive": r}))?);
        } else {
            println!(
                "{} of {} cycles to {depth} m: {:.1} m in {:.0} s, pump {:.1} J, {:.0} J/km (appendix: {:.0} J/km)",
                r.cycles_done,
                a.cycles,
                r.distance_m,
                r.duration_s,
                r.pump_energy_j,
                r.energy_per_km_j,
                r.appendix_energy_per_km_j
            );
        }
        return Ok(());
    }
    let (t, run) = glide_from_rest(&v.glider, v.hydro.as_ref(), a.aoa, net, 10.0, &options)?;
    let s = run.steady;
    let (cd, cl) = (v.coefficients)(s.aoa_deg);
    if a.json {
        let out = json!({
            "source": v.source,
            "trim": t,
            "steady": steady_json(&s, cd, cl, (v.covers)(s.aoa_deg)),
            "samples": run.samples,
        });
        println!("{}", serde_json::to_string(&out)?);
    } else {
        print_summary(&t, &s, cd, cl);
    }
    Ok(())
}

fn steady_json(s: &Steady, cd: f64, cl: f64, covered: bool) -> Value {
    let mut v = serde_json::to_value(s).expect("steady glides serialise");
    v["cd"] = json!(cd);
    v["cl"] = json!(cl);
    v["ld"] = json!(cl / cd);
    v["aoa_in_data_range"] = json!(covered);
    v
}

fn print_summary(t: &Trim, s: &Steady, cd: f64, cl: f64) {
    println!(
        "trim for {:.2} deg: shifter {:.1} mm, ballast {:.3} kg (net {:+.3} kg); predicted glide {:.2} deg at {:.3} m/s",
        t.aoa_deg,
        t.shifter * 1000.0,
        t.ballast,
        t.net_weight,
        t.glide_angle_deg,
        t.speed
    );
    println!(
        "simulated from rest: glide {:.2} deg at {:.3} m/s (vx {:.3}, vz {:.3}), AoA {:.2} deg, pitch {:.2} deg, L/D {:.2}, {:.0} J/km{}",
        s.glide_angle_deg,
        s.speed,
        s.vx,
        s.vz,
        s.aoa_deg,
        s.pitch_deg,
        cl / cd,
        s.energy_per_km_j,
        if s.settled { "" } else { " (NOT settled: run longer)" }
    );
}
