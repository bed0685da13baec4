//! The sphere validation for wall-resolved and transition models: an axisymmetric 5-degree
//! wedge around a sphere, meshed by blockMesh alone.
//!
//! The transition models v1912 ships (kOmegaSSTLM, kkLOmega) need the first cell at y+ ~ 1;
//! a 3D snappyHexMesh case of that resolution costs tens of times the data set's meshes, so
//! their evidence comes from this 2D case (27 000 cells, first cell 4 micrometres), the same
//! solver and the same force integration as the 3D pipeline.

use std::fmt::Write as _;
use std::path::Path;

use crate::case::{dict, directions, transport_properties};
use crate::run::{self, CfdError};
use crate::{coeffs, AngleResult, Flow};

/// Physics of a wedge case. Every one resolves the wall (no wall functions).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WedgeModel {
    /// Steady laminar.
    Laminar,
    /// Fully turbulent k-omega SST, low-Re wall treatment.
    KOmegaSst,
    /// Langtry-Menter gamma-ReTheta transition on k-omega SST.
    KOmegaSstLm,
    /// Walters-Cokljat k-kl-omega transition.
    KkLOmega,
}

impl WedgeModel {
    /// Every model.
    pub const ALL: [WedgeModel; 4] =
        [WedgeModel::Laminar, WedgeModel::KOmegaSst, WedgeModel::KOmegaSstLm, WedgeModel::KkLOmega];

    /// OpenFOAM's name.
    pub fn name(self) -> &'static str {
        match self {
            WedgeModel::Laminar => "laminar",
            WedgeModel::KOmegaSst => "kOmegaSST",
            WedgeModel::KOmegaSstLm => "kOmegaSSTLM",
            WedgeModel::KkLOmega => "kkLOmega",
        }
    }

    /// The model called `name`.
    pub fn by_name(name: &str) -> Option<WedgeModel> {
        WedgeModel::ALL.into_iter().find(|m| m.name() == name)
    }

    fn fields(self) -> &'static [&'static str] {
        match self {
            WedgeModel::Laminar => &[],
            WedgeModel::KOmegaSst => &["k", "omega", "nut"],
            WedgeModel::KOmegaSstLm => &["k", "omega", "nut", "ReThetat", "gammaInt"],
            WedgeModel::KkLOmega => &["kt", "kl", "omega", "nut"],
        }
    }
}

/// One sphere case.
#[derive(Clone, Copy, Debug)]
pub struct SphereWedge {
    /// Sphere diameter (m).
    pub diameter: f64,
    /// Reynolds number on the diameter (sets the speed).
    pub re: f64,
    /// Physics.
    pub model: WedgeModel,
    /// Freestream turbulence intensity (fraction, e.g. 0.001).
    pub tu: f64,
    /// simpleFoam iterations.
    pub iterations: usize,
    /// Fluid (its speed is set from `re`).
    pub flow: Flow,
}

/// Wedge half-angle (deg).
const HALF_ANGLE: f64 = 2.5;
/// Radial cells (graded from the first cell to the outer radius) and cells around each quarter.
const RADIAL: usize = 150;
const AROUND: usize = 90;

/// `fvSchemes` of the 2D wall-resolved validation cases (the sphere wedge, the flat plate):
/// orthogonal blockMesh grids, so no gradient limiting or non-orthogonal limiting, and `div`
/// the turbulence fields' entries.
pub(crate) fn resolved_fv_schemes(div: &str) -> String {
    dict(
        "fvSchemes",
        &format!(
            "ddtSchemes {{ default steadyState; }}\ngradSchemes {{ default Gauss linear; }}\n\
             divSchemes {{ default none; div(phi,U) bounded Gauss linearUpwindV grad(U); {div}\
             div((nuEff*dev2(T(grad(U))))) Gauss linear; }}\n\
             laplacianSchemes {{ default Gauss linear corrected; }}\ninterpolationSchemes {{ default linear; }}\n\
             snGradSchemes {{ default corrected; }}\nwallDist {{ method meshWave; }}\n"
        ),
    )
}

/// The growth g from one cell to the next with which `n` cells, the first `first` long, fill
/// `length` (g >= 1; blockMesh's simpleGrading of such a block is g^(n-1)).
pub(crate) fn geometric_growth(first: f64, length: f64, n: usize) -> f64 {
    let (mut lo, mut hi) = (1.0f64, 2.0f64);
    for _ in 0..200 {
        let g = 0.5 * (lo + hi);
        if first * (g.powi(n as i32) - 1.0) / (g - 1.0) > length {
            hi = g;
        } else {
            lo = g;
        }
    }
    lo
}

impl SphereWedge {
    fn speed(&self) -> f64 {
        self.re * self.flow.nu / self.diameter
    }

    /// First cell height (m): 4 micrometres on a 0.1 m sphere, scaled with the diameter.
    fn first_cell(&self) -> f64 {
        4e-5 * self.diameter
    }

    /// The force coefficients' reference area: the wedge's share of the frontal area.
    pub fn reference_area(&self) -> f64 {
        let frontal = std::f64::consts::PI * self.diameter * self.diameter / 4.0;
        frontal * 2.0 * HALF_ANGLE / 360.0
    }

    fn block_mesh_dict(&self) -> String {
        let r = self.diameter / 2.0;
        let ro = 15.0 * self.diameter;
        let a = HALF_ANGLE.to_radians();
        let point = |x: f64, rad: f64, side: f64| [x, rad * a.cos(), side * rad * a.sin()];
        let polar = |rad: f64, th: f64, side: f64| point(rad * th.cos(), rad * th.sin(), side);
        // In the meridian plane: axis points (theta 0 and 180 deg) are shared by both faces.
        let v = [
            [r, 0.0, 0.0],
            [ro, 0.0, 0.0],
            point(0.0, ro, 1.0),
            point(0.0, r, 1.0),
            point(0.0, ro, -1.0),
            point(0.0, r, -1.0),
            [-ro, 0.0, 0.0],
            [-r, 0.0, 0.0],
        ];
        let grading = geometric_growth(self.first_cell(), ro - r, RADIAL).powi(RADIAL as i32 - 1);
        let p = |q: [f64; 3]| format!("({:.12e} {:.12e} {:.12e})", q[0], q[1], q[2]);
        let q = std::f64::consts::FRAC_PI_4;
        let mut s = String::from("convertToMeters 1;\nvertices (\n");
        for x in v {
            let _ = writeln!(s, "  {}", p(x));
        }
        let _ = write!(
            s,
            ");\nblocks (\n  hex (0 1 4 5 0 1 2 3) ({RADIAL} {AROUND} 1) simpleGrading ({grading:.6} 1 1)\n  \
             hex (5 4 6 7 3 2 6 7) ({RADIAL} {AROUND} 1) simpleGrading ({grading:.6} 1 1)\n);\nedges (\n"
        );
        for (from, to, rad, th, side) in [
            (0, 3, r, q, 1.0),
            (0, 5, r, q, -1.0),
            (3, 7, r, 3.0 * q, 1.0),
            (5, 7, r, 3.0 * q, -1.0),
            (1, 2, ro, q, 1.0),
            (1, 4, ro, q, -1.0),
            (2, 6, ro, 3.0 * q, 1.0),
            (4, 6, ro, 3.0 * q, -1.0),
        ] {
            let _ = writeln!(s, "  arc {from} {to} {}", p(polar(rad, th, side)));
        }
        s + ");\nboundary (\n  sphere { type wall; faces ( (0 0 3 5) (5 3 7 7) ); }\n  \
             farfield { type patch; faces ( (1 4 2 1) (4 6 6 2) ); }\n  \
             front { type wedge; faces ( (0 1 2 3) (3 2 6 7) ); }\n  \
             back { type wedge; faces ( (0 5 4 1) (5 7 6 4) ); }\n  \
             axis { type empty; faces ( (0 1 1 0) (7 6 6 7) ); }\n);\nmergePatchPairs ();\n"
    }

    /// Freestream values of the model's fields.
    fn freestream(&self) -> Vec<(&'static str, f64)> {
        let u = self.speed();
        let k = 1.5 * (self.tu * u).powi(2);
        // Eddy-viscosity ratio 1 in the freestream.
        let omega = k / self.flow.nu;
        let re_theta = crate::case::re_theta_onset(self.tu);
        vec![
            ("k", k),
            ("kt", k),
            ("kl", 0.0),
            ("omega", omega),
            ("nut", 0.0),
            ("ReThetat", re_theta),
            ("gammaInt", 1.0),
        ]
    }

    fn field_file(&self, name: &str) -> String {
        let value = self.freestream().into_iter().find(|(n, _)| *n == name).map_or(0.0, |(_, v)| v);
        let (class, dims) = match name {
            "omega" => ("volScalarField", "[0 0 -1 0 0 0 0]"),
            "nut" => ("volScalarField", "[0 2 -1 0 0 0 0]"),
            "ReThetat" | "gammaInt" => ("volScalarField", "[0 0 0 0 0 0 0]"),
            _ => ("volScalarField", "[0 2 -2 0 0 0 0]"),
        };
        let wall = match (name, self.model) {
            ("k" | "kt" | "kl", _) => "type fixedValue; value uniform 0;".to_string(),
            ("omega", WedgeModel::KkLOmega) => "type zeroGradient;".to_string(),
            ("omega", _) => format!("type omegaWallFunction; value uniform {value:e};"),
            ("nut", _) => "type nutLowReWallFunction; value uniform 0;".to_string(),
            _ => "type zeroGradient;".to_string(),
        };
        let far = if name == "nut" {
            "type calculated; value uniform 0;".to_string()
        } else {
            format!("type inletOutlet; inletValue uniform {value:e}; value uniform {value:e};")
        };
        format!(
            "FoamFile {{ version 2.0; format ascii; class {class}; object {name}; }}\ndimensions {dims};\n\
             internalField uniform {value:e};\nboundaryField\n{{\n  farfield {{ {far} }}\n  sphere {{ {wall} }}\n  \
             front {{ type wedge; }}\n  back {{ type wedge; }}\n  axis {{ type empty; }}\n}}\n"
        )
    }

    /// Writes the case into `dir`.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        for sub in ["system", "constant", "0"] {
            std::fs::create_dir_all(dir.join(sub))?;
        }
        let header = |object: &str| dict(object, "");
        let u = self.speed();
        let (drag, lift) = directions(0.0);
        let turb_fields = self.model.fields().iter().filter(|f| **f != "nut").copied().collect::<Vec<_>>();
        let div: String =
            turb_fields.iter().map(|f| format!("div(phi,{f}) bounded Gauss linearUpwind grad({f}); ")).collect();
        let solved = if turb_fields.is_empty() { String::new() } else { format!("|{}", turb_fields.join("|")) };
        let turbulence = match self.model {
            WedgeModel::Laminar => "simulationType laminar;\n".to_string(),
            m => format!("simulationType RAS;\nRAS {{ RASModel {}; turbulence on; printCoeffs off; }}\n", m.name()),
        };
        let files = [
            ("system/blockMeshDict", header("blockMeshDict") + &self.block_mesh_dict()),
            (
                "system/controlDict",
                header("controlDict")
                    + &format!(
                        "application simpleFoam;\nstartFrom latestTime;\nstartTime 0;\nstopAt endTime;\nendTime {n};\ndeltaT 1;\n\
                         writeControl timeStep;\nwriteInterval {n};\npurgeWrite 1;\nwriteFormat ascii;\nwritePrecision 12;\n\
                         timeFormat general;\ntimePrecision 6;\nrunTimeModifiable false;\n\
                         functions\n{{\n  forceCoeffs1\n  {{\n    type forceCoeffs; libs (\"libforces.so\"); writeControl timeStep; writeInterval 1;\n    \
                         patches (sphere); rho rhoInf; rhoInf {rho}; CofR (0 0 0); liftDir ({} {} {}); dragDir ({} {} {}); pitchAxis (0 1 0);\n    \
                         magUInf {u}; lRef {d}; Aref {area:e};\n  }}\n}}\n",
                        lift[0],
                        lift[1],
                        lift[2],
                        drag[0],
                        drag[1],
                        drag[2],
                        n = self.iterations,
                        rho = self.flow.rho,
                        d = self.diameter,
                        area = self.reference_area(),
                    ),
            ),
            ("system/fvSchemes", resolved_fv_schemes(&div)),
            (
                "system/fvSolution",
                header("fvSolution")
                    + &format!(
                        "solvers\n{{\n  p {{ solver GAMG; tolerance 1e-8; relTol 0.05; smoother GaussSeidel; }}\n  \
                         \"(U{solved})\" {{ solver smoothSolver; smoother symGaussSeidel; tolerance 1e-9; relTol 0.1; }}\n}}\n\
                         SIMPLE {{ nNonOrthogonalCorrectors 0; consistent yes; }}\n\
                         relaxationFactors {{ equations {{ \".*\" 0.7; }} fields {{ p 1; }} }}\n"
                    ),
            ),
            ("constant/transportProperties", transport_properties(self.flow.nu)),
            ("constant/turbulenceProperties", header("turbulenceProperties") + &turbulence),
            (
                "0/U",
                format!(
                    "FoamFile {{ version 2.0; format ascii; class volVectorField; object U; }}\ndimensions [0 1 -1 0 0 0 0];\n\
                     internalField uniform ({u} 0 0);\nboundaryField\n{{\n  farfield {{ type freestreamVelocity; freestreamValue uniform ({u} 0 0); }}\n  \
                     sphere {{ type noSlip; }}\n  front {{ type wedge; }}\n  back {{ type wedge; }}\n  axis {{ type empty; }}\n}}\n"
                ),
            ),
            (
                "0/p",
                "FoamFile { version 2.0; format ascii; class volScalarField; object p; }\ndimensions [0 2 -2 0 0 0 0];\n\
                 internalField uniform 0;\nboundaryField\n{\n  farfield { type freestreamPressure; freestreamValue uniform 0; }\n  \
                 sphere { type zeroGradient; }\n  front { type wedge; }\n  back { type wedge; }\n  axis { type empty; }\n}\n"
                    .to_string(),
            ),
        ];
        for (name, text) in files {
            std::fs::write(dir.join(name), text)?;
        }
        for f in self.model.fields() {
            std::fs::write(dir.join("0").join(f), self.field_file(f))?;
        }
        Ok(())
    }

    /// Meshes and solves; the drag coefficient is the mean of the last quarter of the iterations,
    /// its spread the uncertainty. Returns the result and the cell count.
    pub fn run(&self, dir: &Path) -> Result<(AngleResult, usize), CfdError> {
        self.write(dir)?;
        run::foam(dir, "blockMesh", &[], "")?;
        let solved = run::foam(dir, "simpleFoam", &[], "");
        let log = std::fs::read_to_string(dir.join("log.simpleFoam")).unwrap_or_default();
        if let Err(e) = solved {
            return Err(CfdError::Diverged { aoa_deg: 0.0, reason: format!("simpleFoam stopped: {e}") });
        }
        let text = std::fs::read_to_string(dir.join("postProcessing/forceCoeffs1/0/coefficient.dat"))?;
        let rows = coeffs::parse_coefficients(&text).map_err(|reason| CfdError::Diverged { aoa_deg: 0.0, reason })?;
        // Fixed iterations here (transition models wander slowly): the last quarter is averaged,
        // and the case counts as converged when that quarter's spread is under 1 %.
        let tail = &rows[rows.len() * 3 / 4..];
        let mut r = run::summarise(tail, rows.len(), true, coeffs::final_residuals(&log), 0.0)?;
        r.converged = r.converged && r.cd_std <= 0.01 * r.cd;
        Ok((r, 2 * RADIAL * AROUND))
    }
}
