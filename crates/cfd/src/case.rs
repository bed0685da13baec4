//! Writing an OpenFOAM v1912 case for one hull: background mesh, snappyHexMesh, simpleFoam with
//! forceCoeffs. Half domain (y >= 0) with a symmetry plane at y = 0: the hulls are mirror-symmetric
//! and the flow is in the x-z plane, so half the cells give the same coefficients.

use std::fmt::Write as _;
use std::path::Path;

use glidewright_hull::formats::{self, Units};
use glidewright_hull::TriMesh;

use crate::{Flow, MeshLevel, References};

/// Everything a case needs besides the hull.
#[derive(Clone, Debug)]
pub struct CaseSettings {
    /// Fluid and speed.
    pub flow: Flow,
    /// Mesh resolution.
    pub mesh: MeshLevel,
    /// Reference area, length and moment centre.
    pub refs: References,
    /// simpleFoam iterations per angle.
    pub iterations: usize,
    /// Under-relaxation of U (0.9 in the recipe that ran; the robust retry uses less).
    pub relax_u: f64,
    /// Under-relaxation of k and omega.
    pub relax_turb: f64,
    /// Physics model.
    pub turbulence: Turbulence,
    /// Mesh half the domain (y >= 0) with a symmetry plane; false meshes all of it (to check
    /// that the symmetry holds the coefficients).
    pub half_domain: bool,
}

impl CaseSettings {
    /// The pipeline's standard settings for `hull` (references from the hull, the recipe's
    /// relaxation 0.9 / 0.7, half domain): what the data set and `cfd run` use.
    pub fn standard(flow: Flow, mesh: MeshLevel, hull: &TriMesh, iterations: usize, turbulence: Turbulence) -> CaseSettings {
        CaseSettings {
            flow,
            mesh,
            refs: References::for_hull(hull),
            iterations,
            relax_u: 0.9,
            relax_turb: 0.7,
            turbulence,
            half_domain: true,
        }
    }
}

/// The physics model of a case.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Turbulence {
    /// Laminar (steady): for low-Reynolds validation (sphere at Re 100).
    Laminar,
    /// Fully turbulent k-omega SST with wall functions (the recipe measured here).
    KOmegaSst,
}

impl Turbulence {
    /// Every model, in the order of the docs.
    pub const ALL: [Turbulence; 2] = [Turbulence::KOmegaSst, Turbulence::Laminar];

    /// The model called `name` (as [`Turbulence::name`] writes it).
    pub fn by_name(name: &str) -> Option<Turbulence> {
        Turbulence::ALL.into_iter().find(|t| t.name() == name)
    }

    /// Name as written into results.
    pub fn name(self) -> &'static str {
        match self {
            Turbulence::Laminar => "laminar",
            Turbulence::KOmegaSst => "kOmegaSST",
        }
    }
}

const HEADER: &str = "FoamFile { version 2.0; format ascii; class dictionary; object ";

fn dict(object: &str, body: &str) -> String {
    format!("{HEADER}{object}; }}\n{body}")
}

fn field(class: &str, object: &str, dims: &str, internal: &str, boundary: &str) -> String {
    format!(
        "FoamFile {{ version 2.0; format ascii; class {class}; object {object}; }}\n\
         dimensions {dims};\ninternalField {internal};\nboundaryField\n{{\n{boundary}}}\n"
    )
}

/// Freestream direction for angle of attack `aoa_deg`: U along (cos a, 0, sin a) (flow from
/// below at positive angles; nose at -x), drag along it, lift normal to it in the x-z plane.
pub fn directions(aoa_deg: f64) -> ([f64; 3], [f64; 3]) {
    let a = aoa_deg.to_radians();
    ([a.cos(), 0.0, a.sin()], [-a.sin(), 0.0, a.cos()])
}

fn v3(v: [f64; 3]) -> String {
    format!("({:.12} {:.12} {:.12})", v[0], v[1], v[2])
}

/// Writes the case into `dir` (created), for the first angle `aoa_deg`.
pub fn write_case(dir: &Path, hull: &TriMesh, s: &CaseSettings, aoa_deg: f64) -> std::io::Result<()> {
    for sub in ["system", "constant/triSurface", "0"] {
        std::fs::create_dir_all(dir.join(sub))?;
    }
    std::fs::write(
        dir.join("constant/triSurface/hull.stl"),
        formats::write_stl_ascii(hull, "hull", Units::Metres),
    )?;
    let (lo, hi) = hull.bounds().expect("hull has vertices");
    let l = s.refs.length;
    // Background box: 3 L ahead, 6 L behind, 3 L above, below and to the side.
    let cx = 0.5 * (lo[0] + hi[0]) as f64;
    let (x0, x1) = (cx - 3.0 * l, cx + 6.0 * l);
    let (y0, y1) = (if s.half_domain { 0.0 } else { -3.0 * l }, 3.0 * l);
    let (far_faces, sym_patch) = if s.half_domain {
        ("(0 4 7 3) (1 2 6 5) (3 7 6 2) (0 3 2 1) (4 5 6 7)", "\n  symmetry { type symmetryPlane; faces ( (0 1 5 4) ); }")
    } else {
        ("(0 4 7 3) (1 2 6 5) (3 7 6 2) (0 3 2 1) (4 5 6 7) (0 1 5 4)", "")
    };
    let (z0, z1) = (-3.0 * l, 3.0 * l);
    let h = s.mesh.background_cell(l);
    let n = |a: f64, b: f64| ((b - a) / h).round().max(1.0) as usize;
    let files: Vec<(&str, String)> = vec![
        (
            "system/blockMeshDict",
            dict(
                "blockMeshDict",
                &format!(
                    "convertToMeters 1;\nvertices ( ({x0} {y0} {z0}) ({x1} {y0} {z0}) ({x1} {y1} {z0}) ({x0} {y1} {z0}) \
                     ({x0} {y0} {z1}) ({x1} {y0} {z1}) ({x1} {y1} {z1}) ({x0} {y1} {z1}) );\n\
                     blocks ( hex (0 1 2 3 4 5 6 7) ({} {} {}) simpleGrading (1 1 1) );\n\
                     boundary (\n  farfield {{ type patch; faces ( {far_faces} ); }}{sym_patch}\n);\n",
                    n(x0, x1),
                    n(y0, y1),
                    n(z0, z1)
                ),
            ),
        ),
        ("system/snappyHexMeshDict", snappy(s, [cx + 0.0123, 0.5123 * l, 2.3123 * l])),
        ("system/controlDict", control_dict(s, aoa_deg)),
        ("system/fvSchemes", fv_schemes()),
        ("system/fvSolution", fv_solution(s)),
        (
            "constant/transportProperties",
            dict(
                "transportProperties",
                &format!("transportModel Newtonian;\nnu {:e};\n", s.flow.nu),
            ),
        ),
        (
            "constant/turbulenceProperties",
            dict(
                "turbulenceProperties",
                match s.turbulence {
                    Turbulence::Laminar => "simulationType laminar;\n",
                    Turbulence::KOmegaSst => "simulationType RAS;\nRAS { RASModel kOmegaSST; turbulence on; printCoeffs off; }\n",
                },
            ),
        ),
    ];
    for (name, text) in files {
        std::fs::write(dir.join(name), text)?;
    }
    write_fields(dir, s, aoa_deg)
}

/// (Re)writes the initial fields for angle `aoa_deg` (uniform freestream).
pub fn write_fields(dir: &Path, s: &CaseSettings, aoa_deg: f64) -> std::io::Result<()> {
    let (u_dir, _) = directions(aoa_deg);
    let u = [u_dir[0] * s.flow.speed, u_dir[1] * s.flow.speed, u_dir[2] * s.flow.speed];
    // Freestream turbulence: intensity 0.5 %, eddy viscosity ratio 1.
    let k = 1.5 * (0.005 * s.flow.speed).powi(2);
    let omega = k / s.flow.nu;
    let sym = if s.half_domain { "  symmetry { type symmetryPlane; }\n" } else { "" };
    let files = [
        (
            "U",
            field(
                "volVectorField",
                "U",
                "[0 1 -1 0 0 0 0]",
                &format!("uniform {}", v3(u)),
                &format!(
                    "  farfield {{ type freestreamVelocity; freestreamValue uniform {}; }}\n  hull {{ type noSlip; }}\n{sym}",
                    v3(u)
                ),
            ),
        ),
        (
            "p",
            field(
                "volScalarField",
                "p",
                "[0 2 -2 0 0 0 0]",
                "uniform 0",
                &format!("  farfield {{ type freestreamPressure; freestreamValue uniform 0; }}\n  hull {{ type zeroGradient; }}\n{sym}"),
            ),
        ),
        (
            "k",
            field(
                "volScalarField",
                "k",
                "[0 2 -2 0 0 0 0]",
                &format!("uniform {k:e}"),
                &format!("  farfield {{ type inletOutlet; inletValue uniform {k:e}; value uniform {k:e}; }}\n  hull {{ type kqRWallFunction; value uniform {k:e}; }}\n{sym}"),
            ),
        ),
        (
            "omega",
            field(
                "volScalarField",
                "omega",
                "[0 0 -1 0 0 0 0]",
                &format!("uniform {omega:e}"),
                &format!("  farfield {{ type inletOutlet; inletValue uniform {omega:e}; value uniform {omega:e}; }}\n  hull {{ type omegaWallFunction; value uniform {omega:e}; }}\n{sym}"),
            ),
        ),
        (
            "nut",
            field(
                "volScalarField",
                "nut",
                "[0 2 -1 0 0 0 0]",
                "uniform 0",
                &format!("  farfield {{ type calculated; value uniform 0; }}\n  hull {{ type nutUSpaldingWallFunction; value uniform 0; }}\n{sym}"),
            ),
        ),
    ];
    for (name, text) in files {
        std::fs::write(dir.join("0").join(name), text)?;
    }
    Ok(())
}

fn snappy(s: &CaseSettings, location: [f64; 3]) -> String {
    let m = &s.mesh;
    let mut regions = String::new();
    for (d, level) in m.distance_levels(s.refs.length) {
        let _ = write!(regions, "({d} {level}) ");
    }
    dict(
        "snappyHexMeshDict",
        &format!(
            "castellatedMesh true;\nsnap true;\naddLayers false;\n\
             geometry {{ hull.stl {{ type triSurfaceMesh; name hull; }} }};\n\
             castellatedMeshControls\n{{\n  maxLocalCells 2000000; maxGlobalCells 4000000; minRefinementCells 0;\n  \
             maxLoadUnbalance 0.1; nCellsBetweenLevels 3;\n  features ();\n  \
             refinementSurfaces {{ hull {{ level ({} {}); patchInfo {{ type wall; }} }} }}\n  \
             resolveFeatureAngle 30;\n  refinementRegions {{ hull {{ mode distance; levels ( {regions}); }} }}\n  \
             locationInMesh {};\n  allowFreeStandingZoneFaces true;\n}}\n\
             snapControls {{ nSmoothPatch 3; tolerance 2.0; nSolveIter 30; nRelaxIter 5; nFeatureSnapIter 10; \
             implicitFeatureSnap true; explicitFeatureSnap false; multiRegionFeatureSnap false; }}\n\
             addLayersControls {{ relativeSizes true; layers {{ }} expansionRatio 1.0; finalLayerThickness 0.3; minThickness 0.1; \
             nGrow 0; featureAngle 60; nRelaxIter 3; nSmoothSurfaceNormals 1; nSmoothNormals 3; nSmoothThickness 10; \
             maxFaceThicknessRatio 0.5; maxThicknessToMedialRatio 0.3; minMedialAxisAngle 90; nBufferCellsNoExtrude 0; nLayerIter 50; }}\n\
             meshQualityControls {{ maxNonOrtho 65; maxBoundarySkewness 20; maxInternalSkewness 4; maxConcave 80; \
             minVol 1e-13; minTetQuality 1e-15; minArea -1; minTwist 0.02; minDeterminant 0.001; minFaceWeight 0.02; \
             minVolRatio 0.01; minTriangleTwist -1; nSmoothScale 4; errorReduction 0.75; }}\n\
             mergeTolerance 1e-6;\n",
            m.surface_min,
            m.surface_max,
            v3(location)
        ),
    )
}

/// controlDict with the forceCoeffs function object for angle `aoa_deg`.
pub fn control_dict(s: &CaseSettings, aoa_deg: f64) -> String {
    let (drag, lift) = directions(aoa_deg);
    let r = &s.refs;
    dict(
        "controlDict",
        &format!(
            "application simpleFoam;\nstartFrom latestTime;\nstartTime 0;\nstopAt endTime;\nendTime {};\ndeltaT 1;\n\
             writeControl timeStep;\nwriteInterval {};\npurgeWrite 1;\nwriteFormat binary;\nwritePrecision 8;\n\
             timeFormat general;\ntimePrecision 6;\nrunTimeModifiable false;\n\
             functions\n{{\n  forceCoeffs1\n  {{\n    type forceCoeffs; libs (\"libforces.so\"); writeControl timeStep; writeInterval 1;\n    \
             patches (hull); rho rhoInf; rhoInf {}; CofR {}; liftDir {}; dragDir {}; pitchAxis (0 1 0);\n    \
             magUInf {}; lRef {}; Aref {};\n  }}\n}}\n",
            s.iterations,
            s.iterations,
            s.flow.rho,
            v3(r.moment_centre),
            v3(lift),
            v3(drag),
            s.flow.speed,
            r.length,
            // With half the body meshed, half the reference area gives whole-body coefficients.
            if s.half_domain { 0.5 * r.area } else { r.area }
        ),
    )
}

fn fv_schemes() -> String {
    dict(
        "fvSchemes",
        "ddtSchemes { default steadyState; }\n\
         gradSchemes { default Gauss linear; grad(U) cellLimited Gauss linear 1; }\n\
         divSchemes { default none; div(phi,U) bounded Gauss linearUpwindV grad(U); \
         div(phi,k) bounded Gauss upwind; div(phi,omega) bounded Gauss upwind; \
         div((nuEff*dev2(T(grad(U))))) Gauss linear; }\n\
         laplacianSchemes { default Gauss linear limited corrected 0.33; }\n\
         interpolationSchemes { default linear; }\n\
         snGradSchemes { default limited corrected 0.33; }\n\
         wallDist { method meshWave; }\n",
    )
}

/// fvSolution: SIMPLEC with the settings' under-relaxation.
pub fn fv_solution(s: &CaseSettings) -> String {
    dict(
        "fvSolution",
        &format!(
            "solvers\n{{\n  p {{ solver GAMG; tolerance 1e-7; relTol 0.1; smoother GaussSeidel; }}\n  \
             \"(U|k|omega)\" {{ solver smoothSolver; smoother symGaussSeidel; tolerance 1e-8; relTol 0.1; }}\n}}\n\
             SIMPLE {{ nNonOrthogonalCorrectors 0; consistent yes; }}\n\
             relaxationFactors {{ equations {{ U {}; \"(k|omega)\" {}; }} fields {{ p 1; }} }}\n",
            s.relax_u, s.relax_turb
        ),
    )
}
