//! `glidewright cfd ...`: OpenFOAM runs.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Subcommand;
use glidewright_cfd::case::{CaseSettings, Turbulence};
use glidewright_cfd::{run, Flow, MeshLevel, References};
use glidewright_hull::formats::{self, Units};
use serde_json::json;

#[derive(Subcommand)]
pub enum CfdCommand {
    /// Coefficients of one hull mesh at one or more angles of attack.
    Run {
        /// Closed hull STL.
        #[arg(long)]
        stl: PathBuf,
        /// Units of the STL: m or mm.
        #[arg(long, default_value = "m")]
        units: String,
        /// Angles of attack in degrees, comma-separated.
        #[arg(long, default_value = "0")]
        aoa: String,
        /// Freestream speed (m/s).
        #[arg(long, default_value_t = Flow::default().speed)]
        speed: f64,
        /// Density (kg/m^3).
        #[arg(long, default_value_t = Flow::default().rho)]
        rho: f64,
        /// Kinematic viscosity (m^2/s).
        #[arg(long, default_value_t = Flow::default().nu)]
        nu: f64,
        /// Reference length (m); default the hull's length.
        #[arg(long)]
        length: Option<f64>,
        /// Reference area (m^2); default volume^(2/3).
        #[arg(long)]
        ref_area: Option<f64>,
        /// Mesh level: coarse or medium.
        #[arg(long, default_value = "medium")]
        level: String,
        /// Physics: kOmegaSST (default) or laminar.
        #[arg(long, default_value = "kOmegaSST")]
        turbulence: String,
        /// simpleFoam iterations per angle.
        #[arg(long, default_value_t = 200)]
        iterations: usize,
        /// Keep the case here (default: a temporary folder, removed after).
        #[arg(long)]
        case_dir: Option<PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(cmd: CfdCommand) -> Result<()> {
    let CfdCommand::Run {
        stl,
        units,
        aoa,
        speed,
        rho,
        nu,
        length,
        ref_area,
        level,
        turbulence,
        iterations,
        case_dir,
        json: as_json,
    } = cmd;
    let units = Units::parse(&units).with_context(|| format!("--units must be m or mm, not '{units}'"))?;
    let angles: Vec<f64> = aoa
        .split(',')
        .map(|a| a.trim().parse::<f64>().ok().filter(|v| v.is_finite() && v.abs() <= 90.0))
        .collect::<Option<_>>()
        .with_context(|| format!("--aoa must be degrees in [-90, 90], comma-separated, not '{aoa}'"))?;
    let mesh_level = match level.as_str() {
        "coarse" => MeshLevel::COARSE,
        "medium" => MeshLevel::MEDIUM,
        other => bail!("--level must be coarse or medium, not '{other}'"),
    };
    let turbulence = match turbulence.as_str() {
        "kOmegaSST" => Turbulence::KOmegaSst,
        "laminar" => Turbulence::Laminar,
        other => bail!("--turbulence must be kOmegaSST or laminar, not '{other}'"),
    };
    let flow = Flow { rho, nu, speed };
    if !(speed > 0.0 && rho > 0.0 && nu > 0.0) {
        bail!("--speed, --rho and --nu must be positive");
    }
    let bytes = std::fs::read(&stl).with_context(|| format!("reading {}", stl.display()))?;
    let hull = formats::read_hull_stl(&bytes, units).with_context(|| format!("{} refused", stl.display()))?;
    let mut refs = References::for_hull(&hull);
    if let Some(l) = length {
        refs.length = l;
    }
    if let Some(a) = ref_area {
        refs.area = a;
    }
    let settings = CaseSettings {
        flow,
        mesh: mesh_level,
        refs,
        iterations,
        relax_u: 0.9,
        relax_turb: 0.7,
        turbulence,
    };
    let tmp;
    let dir = match case_dir {
        Some(d) => d,
        None => {
            tmp = tempfile::tempdir()?;
            tmp.path().join("case")
        }
    };
    let start = std::time::Instant::now();
    let meshed = run::mesh_case(&dir, &hull, &settings, angles[0])?;
    let mut results = Vec::new();
    for &a in &angles {
        match run::solve_angle(&meshed, &settings, a) {
            Ok(r) => results.push(json!(r)),
            Err(e) => results.push(json!({"aoa_deg": a, "converged": false, "failed": e.to_string()})),
        }
    }
    let out = json!({
        "stl": stl.display().to_string(),
        "flow": flow, "re": flow.reynolds(refs.length), "references": refs,
        "mesh_level": mesh_level.name, "cells": meshed.cells, "iterations": iterations,
        "turbulence": turbulence.name(), "openfoam_version": "v1912 (Debian 1912.200626)",
        "seconds": start.elapsed().as_secs_f64(),
        "angles": results,
    });
    if as_json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        for r in out["angles"].as_array().unwrap() {
            println!("{r}");
        }
    }
    Ok(())
}
