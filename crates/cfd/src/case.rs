//! Writing an OpenFOAM v1912 case for one hull: background mesh, snappyHexMesh, simpleFoam with
//! forceCoeffs. Half domain (y >= 0) with a symmetry plane at y = 0: the hulls are mirror-symmetric
//! and the flow is in the x-z plane, so half the cells give the same coefficients.

use std::fmt::Write as _;
use std::path::Path;

use glidewright_hull::formats::{self, Units};
use glidewright_hull::TriMesh;

use crate::{coeffs, Flow, MeshLevel, References};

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
    /// Freestream turbulence intensity (fraction of the speed) at the domain's boundary.
    pub inlet_tu: f64,
    /// Mesh half the domain (y >= 0) with a symmetry plane; false meshes all of it (to check
    /// that the symmetry holds the coefficients).
    pub half_domain: bool,
    /// Start each angle after the first from the last settled angle's fields on the same mesh,
    /// the freestream rotated (docs/cfd.md, "Warm starts"); false starts every angle from the
    /// uniform freestream.
    pub warm_start: bool,
    /// The version of the steps between the hull and its coefficients.
    pub pipeline: Pipeline,
}

/// The version of the pipeline's steps between a hull and its coefficients. Every data-set row
/// records the one that made it (`pipeline` in `cfd.csv`), and `cfd reproduce` reruns a row
/// with its own, so a row's numbers can always be had back to the last digit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "u32", into = "u32")]
pub enum Pipeline {
    /// The data set's first 2367 rows: the cells in the order snappyHexMesh's refinement made them.
    One,
    /// The cells renumbered by `renumberMesh` after meshing: the solver's matrices get a tenth of
    /// the bandwidth, 1.16x the samples per core-hour on the same coefficients (docs/cfd.md,
    /// "Pipeline 1 against 2").
    #[default]
    Two,
}

impl Pipeline {
    /// Every version, oldest first.
    pub const ALL: [Pipeline; 2] = [Pipeline::One, Pipeline::Two];

    /// The first version: what a record from before the versions was made by.
    pub fn first() -> Pipeline {
        Pipeline::One
    }

    /// The version's number, as `cfd.csv` and `--pipeline` spell it.
    pub fn number(self) -> u32 {
        match self {
            Pipeline::One => 1,
            Pipeline::Two => 2,
        }
    }

    /// Whether the mesh's cells are renumbered for a narrow matrix band before solving.
    pub fn renumbers(self) -> bool {
        self != Pipeline::One
    }
}

impl TryFrom<u32> for Pipeline {
    type Error = String;
    fn try_from(n: u32) -> Result<Pipeline, String> {
        Pipeline::ALL.into_iter().find(|p| p.number() == n).ok_or_else(|| {
            let known: Vec<String> = Pipeline::ALL.iter().map(|p| p.to_string()).collect();
            format!("unknown pipeline {n} (this build runs {})", known.join(" and "))
        })
    }
}

impl From<Pipeline> for u32 {
    fn from(p: Pipeline) -> u32 {
        p.number()
    }
}

impl std::fmt::Display for Pipeline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.number())
    }
}

/// What a command asks of every case it runs, the hull and the mesh level aside: the fluid, the
/// model, the iteration cap and, if not the model's default, the inlet turbulence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaseRequest {
    /// Fluid and speed.
    pub flow: Flow,
    /// Physics model.
    pub turbulence: Turbulence,
    /// simpleFoam iterations per angle at most.
    pub iterations: usize,
    /// Freestream turbulence intensity (fraction); `None`: the model's default.
    pub inlet_tu: Option<f64>,
    /// The pipeline's version.
    pub pipeline: Pipeline,
}

impl CaseRequest {
    /// The standard settings for `hull` at `level`, with this request's physics.
    pub fn settings(&self, hull: &TriMesh, level: MeshLevel) -> CaseSettings {
        let mut s = CaseSettings::standard(self.flow, level, hull, self.iterations, self.turbulence);
        s.pipeline = self.pipeline;
        if let Some(tu) = self.inlet_tu {
            s.inlet_tu = tu;
        }
        s
    }
}

impl CaseSettings {
    /// The pipeline's standard settings for `hull` (references from the hull, the recipe's
    /// relaxation 0.9 / 0.7, half domain): what the data set and `cfd run` use.
    pub fn standard(
        flow: Flow,
        mesh: MeshLevel,
        hull: &TriMesh,
        iterations: usize,
        turbulence: Turbulence,
    ) -> CaseSettings {
        CaseSettings {
            flow,
            mesh,
            refs: References::for_hull(hull),
            iterations,
            relax_u: 0.9,
            relax_turb: 0.7,
            turbulence,
            inlet_tu: turbulence.default_inlet_tu(),
            half_domain: true,
            warm_start: false,
            pipeline: Pipeline::default(),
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
    /// Langtry-Menter gamma-ReTheta transition on k-omega SST: resolves the wall (first cell at
    /// y+ ~ 1, [`MeshLevel::WALL`]) with no wall functions.
    KOmegaSstLm,
}

impl Turbulence {
    /// Every model, in the order of the docs.
    pub const ALL: [Turbulence; 3] = [Turbulence::KOmegaSst, Turbulence::KOmegaSstLm, Turbulence::Laminar];

    /// The freestream turbulence intensity a case gets unless told otherwise. SST keeps the data
    /// set's 0.5 %. For the transition model it decides where the boundary layer turns
    /// turbulent: 0.1 %, the quiet end of what the ocean's interior gives at a hull's scale
    /// (0.2-0.9 % by a Kolmogorov estimate; the transition study brackets it with 1 %), and the
    /// value at which the sphere wedge met the experiment at Re 1e4 and 1e5 (docs/cfd.md).
    pub fn default_inlet_tu(self) -> f64 {
        match self {
            Turbulence::KOmegaSstLm => 0.001,
            Turbulence::KOmegaSst | Turbulence::Laminar => 0.005,
        }
    }

    /// The transported fields besides U and p.
    pub(crate) fn fields(self) -> &'static [&'static str] {
        match self {
            Turbulence::Laminar => &[],
            Turbulence::KOmegaSst => &["k", "omega"],
            Turbulence::KOmegaSstLm => &["k", "omega", "ReThetat", "gammaInt"],
        }
    }

    /// The simpleFoam iterations a case may take at most unless told otherwise: the transition
    /// model's intermittency settles over thousands of iterations (the wedge needed 1500-2500).
    pub fn default_iterations(self) -> usize {
        match self {
            Turbulence::KOmegaSstLm => 3000,
            Turbulence::KOmegaSst | Turbulence::Laminar => 300,
        }
    }

    /// When a run of this model counts as settled.
    pub fn settling(self) -> coeffs::Settling {
        match self {
            // The intermittency moves the transition line slowly: a longer window, judged a
            // little more loosely, and never before the freestream has crossed the hull a few
            // times over.
            Turbulence::KOmegaSstLm => coeffs::Settling { min_iterations: 600, window: 300, tolerance: 0.003 },
            Turbulence::KOmegaSst | Turbulence::Laminar => coeffs::Settling::default(),
        }
    }

    /// The model called `name` (as [`Turbulence::name`] writes it).
    pub fn by_name(name: &str) -> Option<Turbulence> {
        Turbulence::ALL.into_iter().find(|t| t.name() == name)
    }

    /// Name as written into results.
    pub fn name(self) -> &'static str {
        match self {
            Turbulence::Laminar => "laminar",
            Turbulence::KOmegaSst => "kOmegaSST",
            Turbulence::KOmegaSstLm => "kOmegaSSTLM",
        }
    }
}

/// The prism layers of a wall-resolved level: the first cell at y+ ~ 1, growing by 1.3 to
/// a fifth of the coarsest surface cell (the thickness snappyHexMesh could grow on the data set's
/// hulls: thicker stacks were collapsed back to one or two layers).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallLayers {
    /// First cell height (m).
    pub first: f64,
    /// Growth from one layer to the next.
    pub expansion: f64,
    /// Layers asked of snappyHexMesh.
    pub count: u32,
}

impl WallLayers {
    /// The first cell's y+ the layers aim at.
    pub const TARGET_Y_PLUS: f64 = 1.0;
    const EXPANSION: f64 = 1.3;

    /// Layers for the case: the friction velocity from a turbulent flat plate's skin friction
    /// (0.0576 Re_x^-0.2) at 5 % of the length, higher than anywhere further aft, so the first
    /// cell stays near y+ 1 over most of the hull whether the layer there is laminar or not.
    /// The measured y+ comes back with every result.
    pub fn for_case(s: &CaseSettings) -> WallLayers {
        let re_x = s.flow.reynolds(0.05 * s.refs.length).max(1.0);
        let cf = 0.0576 * re_x.powf(-0.2);
        let u_tau = s.flow.speed * (0.5 * cf).sqrt();
        let first = Self::TARGET_Y_PLUS * s.flow.nu / u_tau;
        let surface_cell = s.mesh.background_cell(s.refs.length) / 2f64.powi(s.mesh.surface_min as i32);
        let growth = (0.2 * surface_cell / first).max(1.0).ln() / Self::EXPANSION.ln();
        WallLayers { first, expansion: Self::EXPANSION, count: 1 + growth.ceil() as u32 }
    }

    /// Total thickness of all layers (m).
    pub fn thickness(&self) -> f64 {
        self.first * (self.expansion.powi(self.count as i32) - 1.0) / (self.expansion - 1.0)
    }
}

const HEADER: &str = "FoamFile { version 2.0; format ascii; class dictionary; object ";

/// An OpenFOAM dictionary file: the header, then `body`.
pub(crate) fn dict(object: &str, body: &str) -> String {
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

/// `changeDictionary`'s instructions for a warm start at `aoa_deg`: the far field's freestream
/// velocity is the only boundary value that turns with the angle. (v1912 names the fields at the
/// top level; it reads an older file's `dictionaryReplacement` as a field of that name.)
pub fn warm_start_dict(s: &CaseSettings, aoa_deg: f64) -> String {
    let (u_dir, _) = directions(aoa_deg);
    let u = v3(u_dir.map(|c| c * s.flow.speed));
    dict(
        "changeDictionaryDict",
        &format!(
            "U\n{{\n  boundaryField\n  {{\n    farfield\n    {{\n      type freestreamVelocity;\n      \
             freestreamValue uniform {u};\n      value uniform {u};\n    }}\n  }}\n}}\n"
        ),
    )
}

fn v3(v: [f64; 3]) -> String {
    format!("({:.12} {:.12} {:.12})", v[0], v[1], v[2])
}

/// Writes the case into `dir` (created), for the first angle `aoa_deg`.
pub fn write_case(dir: &Path, hull: &TriMesh, s: &CaseSettings, aoa_deg: f64) -> std::io::Result<()> {
    for sub in ["system", "constant/triSurface", "0"] {
        std::fs::create_dir_all(dir.join(sub))?;
    }
    std::fs::write(dir.join("constant/triSurface/hull.stl"), formats::write_stl_ascii(hull, "hull", Units::Metres))?;
    let (lo, hi) = hull.bounds().expect("hull has vertices");
    let l = s.refs.length;
    // Background box: 3 L ahead, 6 L behind, 3 L above, below and to the side.
    let cx = 0.5 * (lo[0] + hi[0]) as f64;
    let (x0, x1) = (cx - 3.0 * l, cx + 6.0 * l);
    let (y0, y1) = (if s.half_domain { 0.0 } else { -3.0 * l }, 3.0 * l);
    let (far_faces, sym_patch) = if s.half_domain {
        (
            "(0 4 7 3) (1 2 6 5) (3 7 6 2) (0 3 2 1) (4 5 6 7)",
            "\n  symmetry { type symmetryPlane; faces ( (0 1 5 4) ); }",
        )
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
        ("system/fvSchemes", fv_schemes(s.turbulence)),
        ("system/fvSolution", fv_solution(s)),
        ("constant/transportProperties", transport_properties(s.flow.nu)),
        (
            "constant/turbulenceProperties",
            turbulence_properties(s.turbulence, freestream_turbulence(s.inlet_tu, s.flow)),
        ),
    ];
    for (name, text) in files {
        std::fs::write(dir.join(name), text)?;
    }
    write_fields(dir, s, aoa_deg)
}

/// The Langtry-Menter correlation for the transition-onset momentum-thickness Reynolds
/// number in a freestream of intensity `tu` (fraction): the freestream value of `ReThetat`.
pub fn re_theta_onset(tu: f64) -> f64 {
    let tu_pct = (tu * 100.0).max(0.027);
    if tu_pct <= 1.3 {
        1173.51 - 589.428 * tu_pct + 0.2196 / (tu_pct * tu_pct)
    } else {
        331.5 * (tu_pct - 0.5658).powf(-0.671)
    }
}

/// `constant/transportProperties`: a Newtonian fluid of kinematic viscosity `nu`.
pub(crate) fn transport_properties(nu: f64) -> String {
    dict("transportProperties", &format!("transportModel Newtonian;\nnu {nu:e};\n"))
}

/// The `divSchemes` entries of the model's turbulence fields: first-order upwind for every
/// model, 3D or 2D. On the layered 3D meshes the wedge's linearUpwind blew the transition
/// model's intermittency up within ten iterations (upwind ran the same case cleanly).
pub(crate) fn upwind_turbulence_div(model: Turbulence) -> String {
    model.fields().iter().map(|f| format!("div(phi,{f}) bounded Gauss upwind; ")).collect()
}

/// The freestream's k and omega for intensity `tu` at eddy-viscosity ratio 1.
pub fn freestream_turbulence(tu: f64, flow: Flow) -> (f64, f64) {
    let k = 1.5 * (tu * flow.speed).powi(2);
    (k, k / flow.nu)
}

/// `constant/turbulenceProperties`. The transition model's freestream turbulence is held at its
/// inlet value by Spalart and Rumsey's sustaining terms (`decayControl`): without them a 1 %
/// inlet decays to about 0.26 % by the time it reaches a hull 3 lengths downstream at 0.25 m/s,
/// and the intensity asked for is not the one the boundary layer meets. The data set's SST keeps
/// its decaying freestream, as its rows were computed.
pub fn turbulence_properties(model: Turbulence, (k, omega): (f64, f64)) -> String {
    dict(
        "turbulenceProperties",
        &match model {
            Turbulence::Laminar => "simulationType laminar;\n".to_string(),
            Turbulence::KOmegaSst => {
                "simulationType RAS;\nRAS { RASModel kOmegaSST; turbulence on; printCoeffs off; }\n".to_string()
            }
            Turbulence::KOmegaSstLm => format!(
                "simulationType RAS;\nRAS {{ RASModel kOmegaSSTLM; turbulence on; printCoeffs off; \
                 kOmegaSSTLMCoeffs {{ decayControl yes; kInf {k:e}; omegaInf {omega:e}; }} }}\n"
            ),
        },
    )
}

/// (Re)writes the initial fields for angle `aoa_deg` (uniform freestream).
pub fn write_fields(dir: &Path, s: &CaseSettings, aoa_deg: f64) -> std::io::Result<()> {
    let (u_dir, _) = directions(aoa_deg);
    let u = [u_dir[0] * s.flow.speed, u_dir[1] * s.flow.speed, u_dir[2] * s.flow.speed];
    let (k, omega) = freestream_turbulence(s.inlet_tu, s.flow);
    let sym = if s.half_domain { "  symmetry { type symmetryPlane; }\n" } else { "" };
    let resolved = s.turbulence == Turbulence::KOmegaSstLm;
    let scalar = |name: &str, dims: &str, value: f64, wall: String| {
        let far = format!("type inletOutlet; inletValue uniform {value:e}; value uniform {value:e};");
        field(
            "volScalarField",
            name,
            dims,
            &format!("uniform {value:e}"),
            &format!("  farfield {{ {far} }}\n  hull {{ {wall} }}\n{sym}"),
        )
    };
    // Wall functions on the data set's meshes; on a wall-resolved one k vanishes at the wall
    // and nut follows the low-Reynolds treatment (omegaWallFunction blends to its viscous value).
    let (k_wall, nut_wall) = if resolved {
        ("type fixedValue; value uniform 0;".to_string(), "nutLowReWallFunction")
    } else {
        (format!("type kqRWallFunction; value uniform {k:e};"), "nutUSpaldingWallFunction")
    };
    let mut files = vec![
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
        ("k", scalar("k", "[0 2 -2 0 0 0 0]", k, k_wall)),
        ("omega", scalar("omega", "[0 0 -1 0 0 0 0]", omega, format!("type omegaWallFunction; value uniform {omega:e};"))),
        (
            "nut",
            field(
                "volScalarField",
                "nut",
                "[0 2 -1 0 0 0 0]",
                "uniform 0",
                &format!("  farfield {{ type calculated; value uniform 0; }}\n  hull {{ type {nut_wall}; value uniform 0; }}\n{sym}"),
            ),
        ),
    ];
    if resolved {
        let zero_gradient = || "type zeroGradient;".to_string();
        files.push(("ReThetat", scalar("ReThetat", "[0 0 0 0 0 0 0]", re_theta_onset(s.inlet_tu), zero_gradient())));
        files.push(("gammaInt", scalar("gammaInt", "[0 0 0 0 0 0 0]", 1.0, zero_gradient())));
    }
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
    // Layers are grown against the wall by absolute sizes; featureAngle 180 lets them follow
    // the fins' and wings' edges instead of stopping there. The face-decomposition tet check
    // is off on layered meshes: it refused 70 % of the seaglider's layers (cells of aspect ratio
    // 50-100, which a steady finite-volume solve takes well; checkMesh still reports them).
    // The cell-determinant check likewise refuses the thin layer cells in large surface cells.
    let (min_tet_quality, min_determinant) = if m.wall_layers { ("-1e30", "1e-6") } else { ("1e-15", "0.001") };
    let (add_layers, layers) = match m.wall_layers {
        true => {
            let w = WallLayers::for_case(s);
            (
                "true",
                format!(
                    "relativeSizes false; layers {{ hull {{ nSurfaceLayers {}; }} }} expansionRatio {}; firstLayerThickness {:e}; \
                     minThickness {:e}; nGrow 0; featureAngle 180; nRelaxIter 5; nSmoothSurfaceNormals 1; nSmoothNormals 3; \
                     nSmoothThickness 10; maxFaceThicknessRatio 0.5; maxThicknessToMedialRatio 0.5; minMedialAxisAngle 90; \
                     nBufferCellsNoExtrude 0; nLayerIter 50; nRelaxedIter 20;",
                    w.count, w.expansion, w.first, 0.2 * w.first
                ),
            )
        }
        false => (
            "false",
            "relativeSizes true; layers { } expansionRatio 1.0; finalLayerThickness 0.3; minThickness 0.1; \
             nGrow 0; featureAngle 60; nRelaxIter 3; nSmoothSurfaceNormals 1; nSmoothNormals 3; nSmoothThickness 10; \
             maxFaceThicknessRatio 0.5; maxThicknessToMedialRatio 0.3; minMedialAxisAngle 90; nBufferCellsNoExtrude 0; nLayerIter 50;"
                .to_string(),
        ),
    };
    dict(
        "snappyHexMeshDict",
        &format!(
            "castellatedMesh true;\nsnap true;\naddLayers {add_layers};\n\
             geometry {{ hull.stl {{ type triSurfaceMesh; name hull; }} }};\n\
             castellatedMeshControls\n{{\n  maxLocalCells 2000000; maxGlobalCells 4000000; minRefinementCells 0;\n  \
             maxLoadUnbalance 0.1; nCellsBetweenLevels 3;\n  features ();\n  \
             refinementSurfaces {{ hull {{ level ({} {}); patchInfo {{ type wall; }} }} }}\n  \
             resolveFeatureAngle 30;\n  refinementRegions {{ hull {{ mode distance; levels ( {regions}); }} }}\n  \
             locationInMesh {};\n  allowFreeStandingZoneFaces true;\n}}\n\
             snapControls {{ nSmoothPatch 3; tolerance 2.0; nSolveIter 30; nRelaxIter 5; nFeatureSnapIter 10; \
             implicitFeatureSnap true; explicitFeatureSnap false; multiRegionFeatureSnap false; }}\n\
             addLayersControls {{ {layers} }}\n\
             meshQualityControls {{ maxNonOrtho 65; maxBoundarySkewness 20; maxInternalSkewness 4; maxConcave 80; \
             minVol 1e-13; minTetQuality {min_tet_quality}; minArea -1; minTwist 0.02; minDeterminant {min_determinant}; minFaceWeight 0.02; \
             minVolRatio 0.01; minTriangleTwist -1; nSmoothScale 4; errorReduction 0.75; relaxed {{ maxNonOrtho 75; }} }}\n\
             mergeTolerance 1e-6;\n",
            m.surface_min,
            m.surface_max,
            v3(location)
        ),
    )
}

/// controlDict with the forceCoeffs and yPlus function objects for angle `aoa_deg`. It is read
/// again while the solver runs (`runTimeModifiable`, no modification skew): the settling stop
/// rewrites it with `stopAt writeNow` ([`stop_dict`]), so the settled fields are written.
pub fn control_dict(s: &CaseSettings, aoa_deg: f64) -> String {
    control_dict_stopping(s, aoa_deg, "endTime")
}

/// [`control_dict`] told to write the fields now and stop.
pub fn stop_dict(s: &CaseSettings, aoa_deg: f64) -> String {
    control_dict_stopping(s, aoa_deg, "writeNow")
}

fn control_dict_stopping(s: &CaseSettings, aoa_deg: f64, stop_at: &str) -> String {
    let (drag, lift) = directions(aoa_deg);
    let r = &s.refs;
    dict(
        "controlDict",
        &format!(
            "application simpleFoam;\nstartFrom latestTime;\nstartTime 0;\nstopAt {stop_at};\nendTime {};\ndeltaT 1;\n\
             writeControl timeStep;\nwriteInterval {};\npurgeWrite 1;\nwriteFormat binary;\nwritePrecision 8;\n\
             timeFormat general;\ntimePrecision 6;\nrunTimeModifiable true;\n\
             OptimisationSwitches {{ fileModificationSkew 0; }}\n\
             functions\n{{\n  forceCoeffs1\n  {{\n    type forceCoeffs; libs (\"libforces.so\"); writeControl timeStep; writeInterval 1;\n    \
             patches (hull); rho rhoInf; rhoInf {}; CofR {}; liftDir {}; dragDir {}; pitchAxis (0 1 0);\n    \
             magUInf {}; lRef {}; Aref {};\n  }}\n  \
             yPlus1 {{ type yPlus; libs (\"libfieldFunctionObjects.so\"); executeControl writeTime; writeControl writeTime; }}\n{}}}\n",
            s.iterations,
            s.iterations,
            s.flow.rho,
            v3(r.moment_centre),
            v3(lift),
            v3(drag),
            s.flow.speed,
            r.length,
            // With half the body meshed, half the reference area gives whole-body coefficients.
            if s.half_domain { 0.5 * r.area } else { r.area },
            hull_surface(s)
        ),
    )
}

/// On a wall-resolved level, fields on the hull's faces written as text when the solver stops:
/// y+ per face (how much of the hull the layers bring to y+ <= 1), and for the transition model
/// the intermittency (its wall value is the wall cell's: near 0.02 in a laminar layer, 1 in a
/// turbulent one) and the wall shear stress: where the boundary layer turns turbulent.
fn hull_surface(s: &CaseSettings) -> String {
    if !s.mesh.wall_layers {
        return String::new();
    }
    let (shear, fields) = match s.turbulence {
        Turbulence::KOmegaSstLm => (
            "  wallShearStress1 { type wallShearStress; libs (\"libfieldFunctionObjects.so\"); patches (hull); executeControl writeTime; writeControl writeTime; }\n",
            "yPlus gammaInt wallShearStress",
        ),
        Turbulence::KOmegaSst | Turbulence::Laminar => ("", "yPlus"),
    };
    format!(
        "{shear}  surfaces1 {{ type surfaces; libs (\"libsampling.so\"); writeControl writeTime; surfaceFormat raw; \
         fields ({fields}); interpolationScheme cell; surfaces ( hull {{ type patch; patches (hull); interpolate false; }} ); }}\n"
    )
}

fn fv_schemes(model: Turbulence) -> String {
    let turbulence = upwind_turbulence_div(model);
    dict(
        "fvSchemes",
        &format!(
            "ddtSchemes {{ default steadyState; }}\n\
             gradSchemes {{ default Gauss linear; grad(U) cellLimited Gauss linear 1; }}\n\
             divSchemes {{ default none; div(phi,U) bounded Gauss linearUpwindV grad(U); {turbulence}\
             div((nuEff*dev2(T(grad(U))))) Gauss linear; }}\n\
             laplacianSchemes {{ default Gauss linear limited corrected 0.33; }}\n\
             interpolationSchemes {{ default linear; }}\n\
             snGradSchemes {{ default limited corrected 0.33; }}\n\
             wallDist {{ method meshWave; }}\n"
        ),
    )
}

/// fvSolution: SIMPLEC with the settings' under-relaxation.
pub fn fv_solution(s: &CaseSettings) -> String {
    dict(
        "fvSolution",
        &format!(
            "solvers\n{{\n  p {{ solver GAMG; tolerance 1e-7; relTol 0.1; smoother GaussSeidel; }}\n  \
             \"(U|k|omega|ReThetat|gammaInt)\" {{ solver smoothSolver; smoother symGaussSeidel; tolerance 1e-8; relTol 0.1; }}\n}}\n\
             SIMPLE {{ nNonOrthogonalCorrectors 0; consistent yes; }}\n\
             relaxationFactors {{ equations {{ U {}; \"(k|omega|ReThetat|gammaInt)\" {}; }} fields {{ p 1; }} }}\n",
            s.relax_u, s.relax_turb
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use glidewright_hull::Ellipsoid;

    #[test]
    fn wall_layers_start_near_y_plus_one_and_reach_a_fifth_of_the_surface_cell() {
        let hull = Ellipsoid { resolution: 3, ..Ellipsoid::default() }.mesh();
        let s = CaseSettings::standard(Flow::default(), MeshLevel::WALL, &hull, 100, Turbulence::KOmegaSstLm);
        let w = WallLayers::for_case(&s);
        // 0.25 m/s in seawater on a 1.1 m hull: the friction velocity is about 0.017 m/s.
        assert!(w.first > 3e-5 && w.first < 1.2e-4, "{w:?}");
        let surface_cell = s.mesh.background_cell(s.refs.length) / 2f64.powi(s.mesh.surface_min as i32);
        let last = w.first * w.expansion.powi(w.count as i32 - 1);
        assert!(
            last >= 0.2 * surface_cell && last < 0.2 * surface_cell * w.expansion,
            "last layer {last} for cells {surface_cell}"
        );
        assert!(w.thickness() < surface_cell, "{} m of layers in {surface_cell} m cells", w.thickness());
        // A faster flow has a thinner first cell.
        let fast = CaseSettings { flow: Flow { speed: 2.5, ..Flow::default() }, ..s.clone() };
        assert!(WallLayers::for_case(&fast).first < 0.2 * w.first);
    }

    #[test]
    fn the_transition_model_gets_its_fields_and_the_sea_s_intensity() {
        let hull = Ellipsoid { resolution: 3, ..Ellipsoid::default() }.mesh();
        let s = CaseSettings::standard(Flow::default(), MeshLevel::WALL, &hull, 100, Turbulence::KOmegaSstLm);
        assert_eq!(s.inlet_tu, 0.001);
        let dir = tempfile::tempdir().unwrap();
        write_case(dir.path(), &hull, &s, 5.0).unwrap();
        let read = |f: &str| std::fs::read_to_string(dir.path().join(f)).unwrap();
        assert!(read("0/ReThetat").contains(&format!("{:e}", re_theta_onset(0.001))));
        assert!(read("0/nut").contains("nutLowReWallFunction"));
        assert!(read("system/fvSchemes").contains("div(phi,gammaInt)"));
        assert!(read("system/snappyHexMeshDict").contains("addLayers true;"));
        assert!(read("constant/turbulenceProperties").contains("kOmegaSSTLM"));
        assert!(
            read("constant/turbulenceProperties").contains("decayControl yes"),
            "the freestream intensity must be sustained"
        );
        // Langtry-Menter's correlation: 1137 at 0.1 %, falling with the intensity.
        assert!((re_theta_onset(0.001) - 1136.6).abs() < 0.5);
        assert!(re_theta_onset(0.03) < 200.0);
    }
}
