//! The flat-plate validation of the wall-resolved models: a 2D zero-pressure-gradient plate
//! meshed by blockMesh alone, the skin friction along it against Blasius' laminar line and the
//! turbulent one, and where the transition model turns the boundary layer turbulent against
//! where Langtry-Menter's correlation says it should for the freestream intensity.
//!
//! The same solver, wall treatment, turbulence transport and freestream specification as the
//! hull cases of the wall level ([`crate::case`]), so what the plate shows holds for them.

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::case::{
    dict, freestream_turbulence, re_theta_onset, transport_properties, turbulence_properties, upwind_turbulence_div,
    Turbulence,
};
use crate::run::{self, CfdError};
use crate::wedge::{geometric_growth, resolved_fv_schemes};
use crate::{coeffs, Flow};

/// One plate case.
#[derive(Clone, Copy, Debug)]
pub struct Plate {
    /// Physics.
    pub model: Turbulence,
    /// Freestream turbulence intensity at the inlet (fraction).
    pub tu: f64,
    /// Reynolds number at the plate's end.
    pub re_length: f64,
    /// simpleFoam iterations (fixed: the skin friction is read from the last).
    pub iterations: usize,
    /// The fluid (its speed is set from `re_length` on a 10 m plate).
    pub flow: Flow,
}

/// The plate's length (m). At Re_L 1e7 the flow is 1.05 m/s, at which an unsustained freestream
/// intensity decays several-fold before the leading edge (docs/cfd.md); the transition model's
/// is sustained ([`turbulence_properties`]).
const LENGTH: f64 = 10.0;
/// Cells along the plate, ahead of it, and across the layer.
const ALONG: usize = 300;
const AHEAD: usize = 30;
const ACROSS: usize = 120;

/// Skin friction along the plate.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PlateResult {
    /// Model name.
    pub model: String,
    /// Inlet turbulence intensity.
    pub tu: f64,
    /// (Re_x, Cf) at the wall faces, leading edge first.
    pub cf: Vec<(f64, f64)>,
    /// First Re_x where Cf rises above 1.5 times Blasius' line (after Re_x 1e4): the onset of
    /// transition; none if it stays laminar.
    pub onset_re_x: Option<f64>,
    /// Where Langtry-Menter's correlation puts onset for the inlet intensity: Re_theta_t from
    /// the correlation, Re_x = (Re_theta_t / 0.664)^2 on a Blasius layer.
    pub correlation_onset_re_x: f64,
    /// Largest first-cell y+ on the plate.
    pub y_plus_max: f64,
    /// Cells.
    pub cells: usize,
    /// Wall time (s).
    pub seconds: f64,
}

/// Blasius' laminar skin friction.
pub fn blasius(re_x: f64) -> f64 {
    0.664 / re_x.sqrt()
}

/// The turbulent flat plate's skin friction (Schlichting's 1/5-power law).
pub fn turbulent(re_x: f64) -> f64 {
    0.0576 * re_x.powf(-0.2)
}

/// White's turbulent skin friction, 0.455 / ln^2(0.06 Re_x): closer to experiment than the
/// 1/5-power law above Re_x 1e6.
pub fn turbulent_white(re_x: f64) -> f64 {
    0.455 / (0.06 * re_x).ln().powi(2)
}

impl Plate {
    fn speed(&self) -> f64 {
        self.re_length * self.flow.nu / LENGTH
    }

    /// First cell height: y+ about 0.5 under the turbulent friction at Re_x 1e5, the highest the
    /// turbulent part of the plate sees.
    fn first_cell(&self) -> f64 {
        let u_tau = self.speed() * (0.5 * turbulent(1e5)).sqrt();
        0.5 * self.flow.nu / u_tau
    }

    fn block_mesh_dict(&self) -> String {
        let (x0, l, h, dz) = (-0.1 * LENGTH, LENGTH, 0.05 * LENGTH, 0.01 * LENGTH);
        let dx = 1e-4 * LENGTH;
        let along = geometric_growth(dx, l, ALONG).powi(ALONG as i32 - 1);
        let ahead = 1.0 / geometric_growth(dx, -x0, AHEAD).powi(AHEAD as i32 - 1);
        let across = geometric_growth(self.first_cell(), h, ACROSS).powi(ACROSS as i32 - 1);
        let mut s = String::from("convertToMeters 1;\nvertices (\n");
        for z in [0.0, dz] {
            for (x, y) in [(x0, 0.0), (0.0, 0.0), (l, 0.0), (l, h), (0.0, h), (x0, h)] {
                let _ = writeln!(s, "  ({x} {y} {z})");
            }
        }
        let _ = write!(
            s,
            ");\nblocks (\n  hex (0 1 4 5 6 7 10 11) ({AHEAD} {ACROSS} 1) simpleGrading ({ahead:.8e} {across:.8e} 1)\n  \
             hex (1 2 3 4 7 8 9 10) ({ALONG} {ACROSS} 1) simpleGrading ({along:.8e} {across:.8e} 1)\n);\nedges ();\n\
             boundary (\n  inlet {{ type patch; faces ( (0 6 11 5) ); }}\n  outlet {{ type patch; faces ( (2 3 9 8) ); }}\n  \
             top {{ type symmetryPlane; faces ( (5 11 10 4) (4 10 9 3) ); }}\n  ahead {{ type symmetryPlane; faces ( (0 1 7 6) ); }}\n  \
             plate {{ type wall; faces ( (1 2 8 7) ); }}\n  \
             frontAndBack {{ type empty; faces ( (0 5 4 1) (1 4 3 2) (6 7 10 11) (7 8 9 10) ); }}\n);\nmergePatchPairs ();\n"
        );
        s
    }

    /// Freestream values: the hull cases' specification (eddy viscosity ratio 1; the transition
    /// model's sustained, [`turbulence_properties`]).
    fn freestream(&self, field: &str) -> f64 {
        let (k, omega) = freestream_turbulence(self.tu, Flow { speed: self.speed(), ..self.flow });
        match field {
            "k" => k,
            "omega" => omega,
            "ReThetat" => re_theta_onset(self.tu),
            "gammaInt" => 1.0,
            _ => 0.0,
        }
    }

    fn scalar_field(&self, name: &str) -> String {
        let v = self.freestream(name);
        let dims = match name {
            "omega" => "[0 0 -1 0 0 0 0]",
            "nut" => "[0 2 -1 0 0 0 0]",
            "p" | "k" => "[0 2 -2 0 0 0 0]",
            _ => "[0 0 0 0 0 0 0]",
        };
        let (inlet, outlet, wall) = match name {
            "p" => (
                "type zeroGradient;".to_string(),
                "type fixedValue; value uniform 0;".to_string(),
                "type zeroGradient;".to_string(),
            ),
            "nut" => (
                "type calculated; value uniform 0;".into(),
                "type calculated; value uniform 0;".into(),
                "type nutLowReWallFunction; value uniform 0;".into(),
            ),
            "k" => (
                format!("type fixedValue; value uniform {v:e};"),
                "type zeroGradient;".into(),
                "type fixedValue; value uniform 0;".into(),
            ),
            "omega" => (
                format!("type fixedValue; value uniform {v:e};"),
                "type zeroGradient;".into(),
                format!("type omegaWallFunction; value uniform {v:e};"),
            ),
            _ => (
                format!("type fixedValue; value uniform {v:e};"),
                "type zeroGradient;".into(),
                "type zeroGradient;".into(),
            ),
        };
        format!(
            "FoamFile {{ version 2.0; format ascii; class volScalarField; object {name}; }}\ndimensions {dims};\n\
             internalField uniform {v:e};\nboundaryField\n{{\n  inlet {{ {inlet} }}\n  outlet {{ {outlet} }}\n  plate {{ {wall} }}\n  \
             top {{ type symmetryPlane; }}\n  ahead {{ type symmetryPlane; }}\n  frontAndBack {{ type empty; }}\n}}\n"
        )
    }

    /// Writes the case into `dir`.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        for sub in ["system", "constant", "0"] {
            std::fs::create_dir_all(dir.join(sub))?;
        }
        let u = self.speed();
        let fields = self.model.fields();
        let flow = Flow { speed: u, ..self.flow };
        let turbulence = turbulence_properties(self.model, freestream_turbulence(self.tu, flow));
        let n = self.iterations;
        let files = [
            ("system/blockMeshDict", dict("blockMeshDict", &self.block_mesh_dict())),
            (
                "system/controlDict",
                dict(
                    "controlDict",
                    &format!(
                        "application simpleFoam;\nstartFrom latestTime;\nstartTime 0;\nstopAt endTime;\nendTime {n};\ndeltaT 1;\n\
                         writeControl timeStep;\nwriteInterval {n};\npurgeWrite 1;\nwriteFormat ascii;\nwritePrecision 10;\n\
                         timeFormat general;\ntimePrecision 6;\nrunTimeModifiable false;\n\
                         functions\n{{\n  wallShearStress1 {{ type wallShearStress; libs (\"libfieldFunctionObjects.so\"); patches (plate); \
                         executeControl writeTime; writeControl writeTime; }}\n  \
                         yPlus1 {{ type yPlus; libs (\"libfieldFunctionObjects.so\"); executeControl writeTime; writeControl writeTime; }}\n  \
                         surfaces1 {{ type surfaces; libs (\"libsampling.so\"); writeControl writeTime; surfaceFormat raw; \
                         fields (wallShearStress); interpolationScheme cell; surfaces ( plate {{ type patch; patches (plate); interpolate false; }} ); }}\n}}\n"
                    ),
                ),
            ),
            ("system/fvSchemes", resolved_fv_schemes(&upwind_turbulence_div(self.model))),
            (
                "system/fvSolution",
                dict(
                    "fvSolution",
                    "solvers\n{\n  p { solver GAMG; tolerance 1e-8; relTol 0.05; smoother GaussSeidel; }\n  \
                       \"(U|k|omega|ReThetat|gammaInt)\" { solver smoothSolver; smoother symGaussSeidel; tolerance 1e-10; relTol 0.1; }\n}\n\
                       SIMPLE { nNonOrthogonalCorrectors 0; consistent yes; }\n\
                       relaxationFactors { equations { U 0.9; \"(k|omega|ReThetat|gammaInt)\" 0.7; } fields { p 1; } }\n",
                ),
            ),
            ("constant/transportProperties", transport_properties(self.flow.nu)),
            ("constant/turbulenceProperties", turbulence),
            (
                "0/U",
                format!(
                    "FoamFile {{ version 2.0; format ascii; class volVectorField; object U; }}\ndimensions [0 1 -1 0 0 0 0];\n\
                     internalField uniform ({u} 0 0);\nboundaryField\n{{\n  inlet {{ type fixedValue; value uniform ({u} 0 0); }}\n  \
                     outlet {{ type zeroGradient; }}\n  plate {{ type noSlip; }}\n  top {{ type symmetryPlane; }}\n  \
                     ahead {{ type symmetryPlane; }}\n  frontAndBack {{ type empty; }}\n}}\n"
                ),
            ),
            ("0/p", self.scalar_field("p")),
        ];
        for (name, text) in files {
            std::fs::write(dir.join(name), text)?;
        }
        for f in fields.iter().chain(["nut"].iter()) {
            std::fs::write(dir.join("0").join(f), self.scalar_field(f))?;
        }
        Ok(())
    }

    /// Meshes, solves and reads the skin friction along the plate.
    pub fn run(&self, dir: &Path) -> Result<PlateResult, CfdError> {
        let start = std::time::Instant::now();
        self.write(dir)?;
        run::foam(dir, "blockMesh", &[], "")?;
        if let Err(e) = run::foam(dir, "simpleFoam", &[], "") {
            return Err(CfdError::Diverged { aoa_deg: 0.0, reason: format!("simpleFoam stopped: {e}") });
        }
        let diverged = |reason: String| CfdError::Diverged { aoa_deg: 0.0, reason };
        let raw = dir.join(format!("postProcessing/surfaces1/{}/wallShearStress_plate.raw", self.iterations));
        let text = std::fs::read_to_string(&raw)
            .map_err(|e| diverged(format!("no wall shear stress at {}: {e}", raw.display())))?;
        let (u, nu) = (self.speed(), self.flow.nu);
        let mut cf: Vec<(f64, f64)> = parse_raw_vectors(&text)
            .into_iter()
            .map(|(x, tau)| (u * x / nu, (tau[0] * tau[0] + tau[1] * tau[1]).sqrt() / (0.5 * u * u)))
            .collect();
        cf.sort_by(|a, b| a.0.total_cmp(&b.0));
        if cf.is_empty() || cf.iter().any(|(_, c)| !c.is_finite()) {
            return Err(diverged("the plate's skin friction is missing or not finite".into()));
        }
        let onset_re_x = cf.iter().find(|(re, c)| *re > 1e4 && *c > 1.5 * blasius(*re)).map(|(re, _)| *re);
        let y_text = std::fs::read_to_string(dir.join("postProcessing/yPlus1/0/yPlus.dat")).unwrap_or_default();
        let y_plus_max = coeffs::parse_y_plus(&y_text, "plate").map_or(f64::NAN, |y| y.max);
        Ok(PlateResult {
            model: self.model.name().to_string(),
            tu: self.tu,
            cf,
            onset_re_x,
            correlation_onset_re_x: (re_theta_onset(self.tu) / 0.664).powi(2),
            y_plus_max,
            cells: (ALONG + AHEAD) * ACROSS,
            seconds: start.elapsed().as_secs_f64(),
        })
    }
}

/// Rows `x y z vx vy vz` of a raw surface file of a vector field, as (x, vector).
fn parse_raw_vectors(text: &str) -> Vec<(f64, [f64; 3])> {
    coeffs::raw_rows(text).filter(|v| v.len() == 6).map(|v| (v[0], [v[3], v[4], v[5]])).collect()
}

/// The validation's markdown: Cf at a few Re_x for every case, against both lines, and where
/// each case turned turbulent.
pub fn table(results: &[PlateResult]) -> String {
    let stations = [1e4, 3e4, 1e5, 3e5, 1e6, 3e6, 1e7];
    let mut t = String::from("| model | inlet Tu | ");
    for re in stations {
        let _ = write!(t, "Cf at Re_x {re:.0e} | ");
    }
    t += "onset Re_x (Cf > 1.5 Blasius) | correlation onset Re_x | y+ max | cells | s |\n|---|---|";
    t += &"---|".repeat(stations.len() + 5);
    t += "\n| Blasius (laminar) | - | ";
    for re in stations {
        let _ = write!(t, "{:.5} | ", blasius(re));
    }
    t += "- | - | - | - | - |\n| turbulent (0.0576 Re_x^-0.2) | - | ";
    for re in stations {
        let _ = write!(t, "{:.5} | ", turbulent(re));
    }
    t += "- | - | - | - | - |\n| turbulent (White: 0.455 / ln^2(0.06 Re_x)) | - | ";
    for re in stations {
        let _ = write!(t, "{:.5} | ", turbulent_white(re));
    }
    t += "- | - | - | - | - |\n";
    for r in results {
        let _ = write!(t, "| {} | {} % | ", r.model, r.tu * 100.0);
        for re in stations {
            // The nearest wall face.
            let near = r.cf.iter().min_by(|a, b| (a.0.ln() - re.ln()).abs().total_cmp(&(b.0.ln() - re.ln()).abs()));
            match near {
                Some((x, c)) if (x.ln() - re.ln()).abs() < 0.2 => {
                    let _ = write!(t, "{c:.5} | ");
                }
                _ => t += "- | ",
            }
        }
        let onset = r.onset_re_x.map_or("laminar to the end".into(), |x| format!("{x:.2e}"));
        let _ = writeln!(
            t,
            "{onset} | {:.2e} | {:.2} | {} | {:.0} |",
            r.correlation_onset_re_x, r.y_plus_max, r.cells, r.seconds
        );
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_lines_and_the_raw_reader() {
        assert!((blasius(1e6) - 6.64e-4).abs() < 1e-9);
        assert!((turbulent(1e5) - 0.0576 / 10f64).abs() < 1e-12);
        assert!((turbulent_white(1e7) - 0.00257).abs() < 1e-5);
        let raw = "# Time 1\n# x y z wallShearStress_x wallShearStress_y wallShearStress_z\n0.5 0 0.05 -1e-3 2e-6 0\nbad line\n";
        assert_eq!(parse_raw_vectors(raw), vec![(0.5, [-1e-3, 2e-6, 0.0])]);
    }
}
