//! Print-ready parts of a hull: the paper's last step, which it did by hand in CAD. A design's
//! hull becomes a flooded shell of 3D-printed parts around the internal hardware tube:
//!
//! - **the shell**: the hull minus its inner offset by the wall thickness. The offset is a real
//!   one, the level set of the hull's signed distance (the private `field` module) meshed by Manifold's marching
//!   tetrahedra, so it never self-intersects; where the hull is thinner than two walls (fins,
//!   wing tips) there is no inside left and the hull is printed solid, and small closed pockets
//!   of the offset (a fin just thicker than two walls) are left solid too rather than printed as
//!   sealed air: [`Kit::solid_pockets`] says how much;
//! - **the saddles**: bulkheads across the tube (its diameter plus the clearance cut out) at
//!   least every [`Options::rib_spacing`] along it and at its ends;
//! - **the cuts**: a top and a bottom half on the horizontal plane through the tube axis, each
//!   cut into a grid of cells that fit the print bed ([`Cells`]), with a pair of bulkheads at
//!   every cut (one each side) and dowel holes through both, so neighbours align on pins;
//! - **the bosses**: screw columns across the seam, a clearance hole and a counterbore from the
//!   top, a pilot hole in the bottom half;
//! - **flood and vent holes**: through the bottom shell at the lowest point of the cavity in
//!   every cell and through the top shell at the highest, and through every bulkhead.
//!
//! Every boolean, split and offset is Manifold's (the `manifold-rust` port, pure Rust, so the
//! same code runs in the page); nothing here intersects triangles by hand. Lengths are
//! millimetres throughout.
//!
//! **Invariant:** depends on the hull crate (meshes), `manifold-rust`, `parry3d-f64`, `threemf`
//! and serde only (rayon too behind the native-only `parallel` feature): no file system, no native-only
//! dependency by default (the page's module uses it).

mod field;

use field::HullField;
use glidewright_hull::formats::{self, Units};
use glidewright_hull::TriMesh;
use manifold_rust::linalg::Vec3 as V;
use manifold_rust::manifold::Manifold;
use manifold_rust::types::{MeshGL64, OpType};
use serde::{Deserialize, Serialize};

/// PLA's density (g/cm^3): thin walls print solid, so a part's mass is its volume times this.
pub const PLA_DENSITY: f64 = 1.24;
/// PETG's density (g/cm^3).
pub const PETG_DENSITY: f64 = 1.27;
/// Bulkhead (saddle and joint plate) thickness (mm).
pub const PLATE: f64 = 4.0;
/// Dowel pins at the joints: diameter and length (mm); the holes are 0.2 mm wider.
pub const DOWEL: (f64, f64) = (3.0, 2.0 * PLATE);
/// Flood holes through bulkheads and the shell (diameter, mm).
pub const FLOOD_HOLE: f64 = 6.0;
/// No cell of the bed grid is cut smaller than this along any axis (mm): two joint plates and
/// a bay between them.
pub const MIN_CELL: f64 = 40.0;
/// Screw bosses along the seam on a grid this fine (mm), where the cavity is tall enough.
pub const BOSS_SPACING: f64 = 150.0;
/// Pieces of a cut smaller than this (mm^3, a 3 mm cube) are slivers, not parts.
const SLIVER: f64 = 27.0;
/// Edges of a part shorter than this (mm) are collapsed ([`collapse_short_edges`]): a
/// thousandth of a millimetre, far below any printer's resolution and well above an STL's f32
/// round-off (6e-5 mm at a metre).
const SHORT_EDGE: f64 = 1e-3;
/// The gap between parts laid out side by side in `parts.3mf` (mm).
pub const THREE_MF_GAP: f64 = 10.0;
/// At most this many parts: a bed so small it needs more is refused.
pub const MAX_PARTS: usize = 400;

/// What the parts are made for.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Options {
    /// Shell thickness (mm).
    pub wall: f64,
    /// Print bed (mm): x, y, z.
    pub bed: [f64; 3],
    /// The hardware tube it is built around.
    pub tube: TubeSpec,
    /// Screws across the seam.
    pub screw: Screw,
    /// Saddles along the tube at least this often (mm). 200 mm by default: four bays under the
    /// paper's 0.8 m tube, so none carries more than a quarter of it and every segment of a
    /// 256 mm bed holds one.
    pub rib_spacing: f64,
    /// The inner offset's mesh size (mm): its level set is sampled this finely. 6 mm by
    /// default, a third of the hull's own triangles across (the shipped hulls' ~17 mm): every
    /// boolean and cut after the level set costs by its triangles (313k on the 9-degree optimum
    /// at 6 mm, 702k at 4 mm, from a hull of 10k), and the wall is kept as well as at 4 mm
    /// ([`OFFSET_MARGIN`]).
    pub resolution: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            wall: 2.5,
            bed: [256.0; 3],
            tube: TubeSpec::default(),
            screw: Screw::M3,
            rib_spacing: 200.0,
            resolution: 6.0,
        }
    }
}

/// The internal hardware tube (mm): the paper's is 0.8 m long and 0.11 m across.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TubeSpec {
    /// Length.
    pub length: f64,
    /// Outer diameter.
    pub diameter: f64,
    /// Room left around it by every part.
    pub clearance: f64,
}

impl Default for TubeSpec {
    fn default() -> Self {
        TubeSpec { length: 800.0, diameter: 110.0, clearance: 0.5 }
    }
}

/// Metric screws the seam can be closed with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Screw {
    /// M2.
    M2,
    /// M2.5.
    M2_5,
    /// M3.
    M3,
    /// M4.
    M4,
}

/// Hole and head sizes of a [`Screw`] (mm).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ScrewSizes {
    /// Clearance hole in the top half.
    pub clearance_hole: f64,
    /// Pilot hole the screw cuts its thread into, in the bottom half.
    pub pilot_hole: f64,
    /// Head diameter; the counterbore is 1 mm wider.
    pub head: f64,
    /// The screw's length (a stock length: the 10 mm of the top boss under the head plus the
    /// thread in the bottom one).
    pub length: f64,
}

impl Screw {
    /// Every screw, by name.
    pub const ALL: [(&'static str, Screw); 4] =
        [("m2", Screw::M2), ("m2.5", Screw::M2_5), ("m3", Screw::M3), ("m4", Screw::M4)];

    /// The screw called `name` (`m3`).
    pub fn by_name(name: &str) -> Option<Screw> {
        Self::ALL.iter().find(|(n, _)| n.eq_ignore_ascii_case(name)).map(|(_, s)| *s)
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        Self::ALL.iter().find(|(_, s)| *s == self).map_or("", |(n, _)| n)
    }

    /// Its holes (ISO 273 medium clearance; pilot holes for thread-forming into plastic).
    pub fn sizes(self) -> ScrewSizes {
        let (clearance_hole, pilot_hole, head, length) = match self {
            Screw::M2 => (2.4, 1.6, 3.8, 14.0),
            Screw::M2_5 => (2.9, 2.05, 4.5, 16.0),
            Screw::M3 => (3.4, 2.5, 5.5, 16.0),
            Screw::M4 => (4.5, 3.3, 7.0, 20.0),
        };
        ScrewSizes { clearance_hole, pilot_hole, head, length }
    }

    /// The boss's diameter: the counterbore plus a 1.5 mm wall.
    fn boss(self) -> f64 {
        self.sizes().head + 1.0 + 3.0
    }
}

/// An option of [`Options`], so a message can name it in the words of whoever set it: the
/// CLI's flag ([`OptionName::flag`]) or the page's field ([`OptionName::describe`], as its
/// label reads).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OptionName {
    /// [`Options::wall`].
    Wall,
    /// A side of [`Options::bed`].
    Bed,
    /// [`TubeSpec::length`].
    TubeLength,
    /// [`TubeSpec::diameter`].
    TubeDiameter,
    /// [`TubeSpec::clearance`].
    Clearance,
    /// [`Options::rib_spacing`].
    RibSpacing,
    /// [`Options::resolution`].
    Resolution,
}

impl OptionName {
    /// The `glidewright fabricate` flag that sets it.
    pub fn flag(self) -> &'static str {
        match self {
            OptionName::Wall => "--wall",
            OptionName::Bed => "--bed",
            OptionName::TubeLength => "--tube-length",
            OptionName::TubeDiameter => "--tube-diameter",
            OptionName::Clearance => "--clearance",
            OptionName::RibSpacing => "--rib-spacing",
            OptionName::Resolution => "--resolution",
        }
    }

    /// What it is, in words (the page's labels).
    pub fn describe(self) -> &'static str {
        match self {
            OptionName::Wall => "the wall",
            OptionName::Bed => "each side of the print bed",
            OptionName::TubeLength => "the tube's length",
            OptionName::TubeDiameter => "the tube's diameter",
            OptionName::Clearance => "the room around the tube",
            OptionName::RibSpacing => "the saddles' spacing",
            OptionName::Resolution => "the inner surface's grid step",
        }
    }
}

/// Why a hull cannot be made into parts. Nothing is written for any of these.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FabError {
    /// An option out of its range (or not a number).
    #[error("{} must be a number in {lo}..={hi} mm, not {value}", option.describe())]
    Option {
        /// Which option.
        option: OptionName,
        /// The value given.
        value: f64,
        /// Its smallest accepted value (mm).
        lo: f64,
        /// Its largest accepted value (mm).
        hi: f64,
    },
    /// The hull's mesh is not a closed manifold.
    #[error("the hull is not a closed manifold mesh ({0})")]
    NotManifold(String),
    /// The wall leaves nothing inside.
    #[error(
        "a {wall} mm wall leaves no room inside this hull: its thickest point is {thickest:.1} mm across, so the wall can be at most {max_wall:.1} mm (thinner by {short:.1} mm)",
        short = wall - max_wall
    )]
    WallTooThick {
        /// The wall asked for (mm).
        wall: f64,
        /// The diameter of the largest ball inside the hull (mm).
        thickest: f64,
        /// The thickest wall that leaves an inside (mm).
        max_wall: f64,
    },
    /// The tube does not fit inside the wall at the clearance.
    #[error(
        "the hull cannot hold the {diameter} x {length} mm tube at {clearance} mm clearance inside a {wall} mm wall: the wall reaches {by:.1} mm into the tube's room, {at:.0} mm from the nose"
    )]
    TubeDoesNotFit {
        /// Tube diameter (mm).
        diameter: f64,
        /// Tube length (mm).
        length: f64,
        /// Clearance (mm).
        clearance: f64,
        /// Wall (mm).
        wall: f64,
        /// How far the wall's inside comes into the room, at worst (mm).
        by: f64,
        /// Where, from the nose along the axis (mm).
        at: f64,
    },
    /// The bed cannot take a part of the smallest cell.
    #[error("{0}")]
    BedTooSmall(String),
    /// Manifold could not finish an operation.
    #[error("the geometry kernel failed while making {step}: {status}")]
    Kernel {
        /// What was being made.
        step: String,
        /// Manifold's status.
        status: String,
    },
}

/// Which half of the seam a part belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Half {
    /// Above the seam.
    Top,
    /// Below the seam.
    Bottom,
}

/// A triangle mesh in millimetres (counter-clockwise from outside).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PartMesh {
    /// Vertices (mm).
    pub positions: Vec<[f64; 3]>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
}

impl PartMesh {
    /// As the hull crate's mesh (f32, metres, as all its meshes are), for its STL writer.
    pub fn to_trimesh(&self) -> TriMesh {
        TriMesh {
            positions: self.positions.iter().map(|p| p.map(|c| (c / 1000.0) as f32)).collect(),
            triangles: self.triangles.clone(),
        }
    }

    /// The box from `lo` to `hi`: 8 corners, 12 triangles.
    pub fn cuboid(lo: [f64; 3], hi: [f64; 3]) -> PartMesh {
        let corner = |i: u32| [0, 1, 2].map(|k| if i >> k & 1 == 1 { hi[k] } else { lo[k] });
        PartMesh {
            positions: (0..8).map(corner).collect(),
            triangles: vec![
                [0, 2, 1],
                [1, 2, 3],
                [4, 5, 6],
                [5, 7, 6],
                [0, 1, 4],
                [1, 5, 4],
                [2, 6, 3],
                [3, 6, 7],
                [0, 4, 2],
                [2, 4, 6],
                [1, 3, 5],
                [3, 7, 5],
            ],
        }
    }

    /// Enclosed volume (mm^3).
    pub fn volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize]);
                (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0]))
                    / 6.0
            })
            .sum()
    }

    /// Whether every edge is shared by exactly two triangles that run it in opposite
    /// directions: closed, oriented and manifold.
    pub fn is_closed_manifold(&self) -> bool {
        let mut edges = std::collections::HashMap::new();
        for t in &self.triangles {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0u32) += 1;
            }
        }
        !self.triangles.is_empty() && edges.iter().all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1))
    }

    /// The axis-aligned box.
    pub fn bounds(&self) -> [[f64; 3]; 2] {
        let (lo, hi) = field::bounds(&self.positions);
        [lo, hi]
    }
}

/// How a part lies on the bed: printed = `rotation` x assembled + `offset` (mm), the part's
/// lowest corner at the bed's origin.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    /// A rotation by quarter turns (rows of 0 and +-1).
    pub rotation: [[i8; 3]; 3],
    /// Then this translation (mm).
    pub offset: [f64; 3],
}

impl Placement {
    /// `p` (assembled) on the bed.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|r| (0..3).map(|c| self.rotation[r][c] as f64 * p[c]).sum::<f64>() + self.offset[r])
    }
}

/// What was checked on a part.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartChecks {
    /// Every edge shared by two opposite triangles (closed, oriented, manifold).
    pub closed_manifold: bool,
    /// The printed part inside the bed.
    pub fits_bed: bool,
    /// Its STL, read back (corners welded by their f32 position, as slicers do), is the same
    /// closed manifold: false only where the part's surface touches itself at a point or an
    /// edge, which an STL cannot keep apart.
    pub stl_manifold: bool,
}

/// One printed part.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    /// File name stem, e.g. `top-x1-y0-z0`.
    pub name: String,
    /// Which half.
    pub half: Half,
    /// Its cell in the bed grid (x, y, z index).
    pub cell: [usize; 3],
    /// Where it sits in the assembled glider (mm).
    pub assembled: PartMesh,
    /// How it goes on the bed.
    pub placement: Placement,
    /// Its volume (mm^3).
    pub volume: f64,
    /// What was checked.
    pub checks: PartChecks,
}

impl Part {
    /// The part as printed: rotated and moved onto the bed.
    pub fn printed(&self) -> PartMesh {
        PartMesh {
            positions: self.assembled.positions.iter().map(|&p| self.placement.apply(p)).collect(),
            triangles: self.assembled.triangles.clone(),
        }
    }

    /// Its report line.
    pub fn report(&self) -> PartReport {
        let [lo, hi] = self.assembled.bounds();
        PartReport {
            name: self.name.clone(),
            file: format!("{}.stl", self.name),
            half: self.half,
            cell: self.cell,
            bounds_mm: [lo, hi],
            size_on_bed_mm: self.printed().bounds()[1],
            volume_cm3: self.volume / 1000.0,
            mass_pla_g: self.volume / 1000.0 * PLA_DENSITY,
            mass_petg_g: self.volume / 1000.0 * PETG_DENSITY,
            placement: self.placement,
            checks: self.checks,
        }
    }
}

/// A part's line in `parts.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartReport {
    /// Name.
    pub name: String,
    /// Its STL.
    pub file: String,
    /// Which half.
    pub half: Half,
    /// Its cell (x, y, z index).
    pub cell: [usize; 3],
    /// Its box in the assembled glider (mm).
    pub bounds_mm: [[f64; 3]; 2],
    /// Its extent as it lies on the bed (mm).
    pub size_on_bed_mm: [f64; 3],
    /// Volume (cm^3).
    pub volume_cm3: f64,
    /// Printed mass in PLA (g).
    pub mass_pla_g: f64,
    /// Printed mass in PETG (g).
    pub mass_petg_g: f64,
    /// How it lies on the bed.
    pub placement: Placement,
    /// What was checked.
    pub checks: PartChecks,
}

/// The grid of bed-sized cells the halves are cut into.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cells {
    /// Cut positions along x and y (mm), interior cuts only, and along z as distances from the
    /// seam (each half cut at the same distances).
    pub cuts: [Vec<f64>; 3],
}

impl Cells {
    /// Every cut plane as (axis, position): the z cuts on both sides of the seam at `seam`.
    pub fn planes(&self, seam: f64) -> Vec<(usize, f64)> {
        let mut planes: Vec<(usize, f64)> = Vec::new();
        for (axis, cuts) in self.cuts.iter().enumerate() {
            for &c in cuts {
                match axis {
                    2 => planes.extend([(2, seam + c), (2, seam - c)]),
                    _ => planes.push((axis, c)),
                }
            }
        }
        planes
    }
}

/// The parts of one hull and what was made.
#[derive(Clone, Debug, PartialEq)]
pub struct Kit {
    /// The options they were made with.
    pub options: Options,
    /// Every part.
    pub parts: Vec<Part>,
    /// The shell with its saddles, plates and bosses, before the cuts (mm^3): the parts' union.
    pub assembled_volume: f64,
    /// The tube's axis: from and to (mm).
    pub tube_axis: [[f64; 3]; 2],
    /// The seam's height (mm).
    pub seam_z: f64,
    /// Saddle positions along x (mm), the joint plates at x cuts among them.
    pub saddles: Vec<f64>,
    /// The bed grid.
    pub cells: Cells,
    /// Screw bosses (x, y of their axes, mm).
    pub bosses: Vec<[f64; 2]>,
    /// Flood (bottom) and vent (top) holes through the shell (x, y, mm).
    pub flood_holes: Vec<[f64; 2]>,
    /// Vent holes through the top shell (x, y, mm).
    pub vent_holes: Vec<[f64; 2]>,
    /// Dowel pins at the joints.
    pub dowels: usize,
    /// Pockets of the inner offset left solid (count, and their volume in cm^3): parts of fins
    /// just thicker than two walls, which would otherwise print as sealed air.
    pub solid_pockets: (usize, f64),
    /// Closed voids inside parts (water cannot reach them: sealed air).
    pub sealed_voids: usize,
    /// Pieces the cuts left smaller than a 3 mm cube, not printed: how many, and their signed
    /// volume (mm^3; an inside-out one is a void left filled). The parts' volumes and this add
    /// up to [`Kit::assembled_volume`].
    pub slivers: (usize, f64),
    /// The shell's volume alone (mm^3).
    pub shell_volume: f64,
}

/// `parts.json`: every part and the assembly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KitReport {
    /// The options they were made with.
    pub options: Options,
    /// Every part.
    pub parts: Vec<PartReport>,
    /// Total printed mass in PLA and PETG (g).
    pub total_mass_g: (f64, f64),
    /// The tube's axis (mm).
    pub tube_axis: [[f64; 3]; 2],
    /// The seam's height (mm).
    pub seam_z: f64,
    /// Saddles along x (mm).
    pub saddles: Vec<f64>,
    /// The bed grid's cuts.
    pub cells: Cells,
    /// Screws across the seam: how many, and which.
    pub screws: (usize, String),
    /// Dowel pins (3 x 8 mm).
    pub dowels: usize,
    /// Flood and vent holes through the shell.
    pub shell_holes: (usize, usize),
    /// Pockets left solid (count, cm^3).
    pub solid_pockets: (usize, f64),
    /// Closed voids inside parts, which water cannot reach (should be none).
    pub sealed_voids: usize,
    /// Slivers of the cuts not printed (count, signed mm^3).
    #[serde(default)]
    pub slivers: (usize, f64),
}

impl Kit {
    /// Its `parts.json`.
    pub fn report(&self) -> KitReport {
        let parts: Vec<PartReport> = self.parts.iter().map(Part::report).collect();
        let s = self.options.screw.sizes();
        KitReport {
            options: self.options,
            total_mass_g: (parts.iter().map(|p| p.mass_pla_g).sum(), parts.iter().map(|p| p.mass_petg_g).sum()),
            parts,
            tube_axis: self.tube_axis,
            seam_z: self.seam_z,
            saddles: self.saddles.clone(),
            cells: self.cells.clone(),
            screws: (self.bosses.len(), format!("{} x {} mm", self.options.screw.name().to_uppercase(), s.length)),
            dowels: self.dowels,
            shell_holes: (self.flood_holes.len(), self.vent_holes.len()),
            solid_pockets: self.solid_pockets,
            sealed_voids: self.sealed_voids,
            slivers: self.slivers,
        }
    }

    /// Everything a builder downloads, as (file name, bytes): each part's STL (millimetres, as
    /// it lies on the bed), all of them in `parts.3mf` ([`Kit::three_mf`]), `parts.json` and
    /// the assembly order `README.txt`. The CLI writes
    /// them as a folder, the page as a zip: the same files either way.
    pub fn files(&self) -> Vec<(String, Vec<u8>)> {
        let mut files: Vec<(String, Vec<u8>)> = self
            .parts
            .iter()
            .map(|part| {
                (
                    format!("{}.stl", part.name),
                    formats::write_stl_binary(&part.printed().to_trimesh(), Units::Millimetres),
                )
            })
            .collect();
        let report = serde_json::to_string_pretty(&self.report()).expect("a kit's report is plain data");
        files.push(("parts.3mf".into(), self.three_mf()));
        files.push(("parts.json".into(), (report + "\n").into_bytes()));
        files.push(("README.txt".into(), self.assembly().into_bytes()));
        files
    }

    /// Every part in one 3MF (`parts.3mf`, by the `threemf` crate): each an object named as its
    /// STL, as it lies on the bed, laid out along x [`THREE_MF_GAP`] apart so that none overlaps
    /// another when a slicer opens the file. Coordinates are rounded to 1e-4 mm (an STL's f32
    /// keeps ~6e-5 mm at a metre; no edge is shorter than 1e-3 mm), which keeps the XML short.
    pub fn three_mf(&self) -> Vec<u8> {
        use threemf::model::{Build, Item, Mesh, Model, Object, Resources, Triangle, Triangles, Vertex, Vertices};
        let round = |c: f64| (c * 1e4).round() / 1e4;
        let mut objects = Vec::new();
        let mut items = Vec::new();
        let mut x = 0.0;
        for (id, part) in (1..).zip(&self.parts) {
            let printed = part.printed();
            let vertex = |p: &[f64; 3]| Vertex { x: round(p[0]), y: round(p[1]), z: round(p[2]) };
            let triangle = |t: &[u32; 3]| Triangle { v1: t[0] as usize, v2: t[1] as usize, v3: t[2] as usize };
            objects.push(Object {
                id,
                name: Some(part.name.clone()),
                mesh: Some(Mesh {
                    vertices: Vertices { vertex: printed.positions.iter().map(vertex).collect() },
                    triangles: Triangles { triangle: printed.triangles.iter().map(triangle).collect() },
                }),
                ..Object::default()
            });
            items.push(Item {
                objectid: id,
                transform: Some([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, round(x), 0.0, 0.0]),
                partnumber: None,
            });
            x += printed.bounds()[1][0] + THREE_MF_GAP;
        }
        let model = Model {
            resources: Resources { object: objects, basematerials: None },
            build: Build { item: items },
            ..Model::default()
        };
        let mut bytes = std::io::Cursor::new(Vec::new());
        threemf::write(&mut bytes, model).expect("a 3MF written to memory");
        bytes.into_inner()
    }

    /// The assembly order (`README.txt`).
    pub fn assembly(&self) -> String {
        let r = self.report();
        let mut s = String::from("Glidewright printed shell: assembly\n\n");
        s += &format!(
            "{} parts, {:.0} g in PLA ({:.0} g in PETG); wall {} mm; print them solid (100 % infill) in the orientation of their STL.\n\
             You need: {} screws {} , {} dowel pins {} x {} mm, and the {} x {} mm tube.\n\n",
            r.parts.len(),
            r.total_mass_g.0,
            r.total_mass_g.1,
            self.options.wall,
            r.screws.0,
            r.screws.1,
            r.dowels,
            DOWEL.0,
            DOWEL.1,
            self.options.tube.diameter,
            self.options.tube.length
        );
        s += "1. Glue the bottom half's parts together in order along the glider (x), dowels in the holes of each joint's two bulkheads: ";
        s += &names(&r.parts, Half::Bottom);
        s += ".\n2. Lay the tube in the bottom half's saddles.\n3. Glue the top half's parts the same way: ";
        s += &names(&r.parts, Half::Top);
        s += ".\n4. Close the top half over the tube and drive the screws through the top bosses into the bottom ones.\n";
        s += &format!(
            "5. Check the {} flood holes (bottom) and {} vent holes (top) are open: the shell fills with water and lets the air out; it carries no load of pressure.\n",
            r.shell_holes.0, r.shell_holes.1
        );
        if self.sealed_voids > 0 {
            s += &format!(
                "\nWarning: {} part(s) enclose a void no flood hole reaches: drill a 6 mm hole into it before use, or it holds air.\n",
                self.sealed_voids
            );
        }
        if self.solid_pockets.0 > 0 {
            s += &format!(
                "\nNote: {} thin region(s) ({:.1} cm^3) are solid rather than hollow: fins and tips thinner than about two walls.\n",
                self.solid_pockets.0, self.solid_pockets.1
            );
        }
        s
    }
}

fn names(parts: &[PartReport], half: Half) -> String {
    parts.iter().filter(|p| p.half == half).map(|p| p.name.as_str()).collect::<Vec<_>>().join(", ")
}

fn v(p: [f64; 3]) -> V {
    V::new(p[0], p[1], p[2])
}

fn to_manifold(points: &[[f64; 3]], triangles: &[[u32; 3]]) -> Manifold {
    let gl = MeshGL64 {
        num_prop: 3,
        vert_properties: points.iter().flatten().copied().collect(),
        tri_verts: triangles.iter().flatten().map(|&i| i as u64).collect(),
        ..Default::default()
    };
    Manifold::from_mesh_gl64(&gl)
}

fn to_part_mesh(m: &Manifold) -> PartMesh {
    let gl = m.get_mesh_gl64(-1);
    let np = gl.num_prop as usize;
    PartMesh {
        positions: gl.vert_properties.chunks_exact(np).map(|c| [c[0], c[1], c[2]]).collect(),
        triangles: gl.tri_verts.chunks_exact(3).map(|t| [t[0] as u32, t[1] as u32, t[2] as u32]).collect(),
    }
}

fn checked(m: Manifold, step: &str) -> Result<Manifold, FabError> {
    match m.status() {
        manifold_rust::types::Error::NoError => Ok(m),
        status => Err(FabError::Kernel { step: step.into(), status: format!("{status:?}") }),
    }
}

/// A box spanning `[from, to]` along `axis` and the box `lo..hi` (widened by 1 mm) on the others.
fn slab(axis: usize, from: f64, to: f64, lo: [f64; 3], hi: [f64; 3]) -> Manifold {
    let mut a = lo.map(|c| c - 1.0);
    let mut b = hi.map(|c| c + 1.0);
    a[axis] = from;
    b[axis] = to;
    Manifold::cube(v([b[0] - a[0], b[1] - a[1], b[2] - a[2]]), false).translate(v(a))
}

/// A cylinder of `radius` along `axis` from `from` to `to`, through `centre` (its `axis`
/// coordinate ignored).
fn rod(axis: usize, centre: [f64; 3], radius: f64, from: f64, to: f64, segments: i32) -> Manifold {
    let c = Manifold::cylinder(to - from, radius, radius, segments);
    let mut at = centre;
    at[axis] = from;
    let turned = match axis {
        0 => c.rotate(0.0, 90.0, 0.0),
        1 => c.rotate(-90.0, 0.0, 0.0),
        _ => c,
    };
    turned.translate(v(at))
}

/// Union-find with path halving, the smaller root winning a join (so each group is represented
/// by its lowest index): the groups of touching boxes in [`union`] and of welded vertices in
/// [`collapse_short_edges`]. Written here: fifteen lines, where a crate would be a dependency of
/// the page's module for them.
struct DisjointSets(Vec<usize>);

impl DisjointSets {
    fn new(n: usize) -> DisjointSets {
        DisjointSets((0..n).collect())
    }

    fn find(&mut self, mut i: usize) -> usize {
        while self.0[i] != i {
            self.0[i] = self.0[self.0[i]];
            i = self.0[i];
        }
        i
    }

    fn join(&mut self, a: usize, b: usize) {
        let (a, b) = (self.find(a), self.find(b));
        self.0[a.max(b)] = a.min(b);
    }
}

/// The union of `parts`. `manifold-rust`'s `batch_boolean` folds left (each part joined to
/// the growing whole: 2.7 s for the 9-degree optimum's 441 hole cutters), so the parts are
/// grouped here by overlapping boxes, each group joined pairwise as a balanced tree, and the
/// groups, whose boxes are apart, put side by side without a boolean (`compose`).
fn union(parts: Vec<Manifold>) -> Manifold {
    let boxes: Vec<[[f64; 3]; 2]> = parts
        .iter()
        .map(|m| {
            let b = m.bounding_box();
            [[b.min.x, b.min.y, b.min.z], [b.max.x, b.max.y, b.max.z]]
        })
        .collect();
    let touch = |a: &[[f64; 3]; 2], b: &[[f64; 3]; 2]| (0..3).all(|k| a[0][k] <= b[1][k] && b[0][k] <= a[1][k]);
    // Groups by union-find over the pairs of touching boxes.
    let mut sets = DisjointSets::new(parts.len());
    for i in 0..parts.len() {
        for j in i + 1..parts.len() {
            if touch(&boxes[i], &boxes[j]) {
                sets.join(i, j);
            }
        }
    }
    let mut groups: Vec<Vec<Manifold>> = Vec::new();
    let mut group_of = vec![usize::MAX; parts.len()];
    for (i, part) in parts.into_iter().enumerate() {
        let r = sets.find(i);
        if group_of[r] == usize::MAX {
            group_of[r] = groups.len();
            groups.push(Vec::new());
        }
        groups[group_of[r]].push(part);
    }
    let joined: Vec<Manifold> = groups
        .into_iter()
        .map(|mut level| {
            while level.len() > 1 {
                let mut next = Vec::with_capacity(level.len().div_ceil(2));
                let mut pairs = level.into_iter();
                while let Some(a) = pairs.next() {
                    next.push(match pairs.next() {
                        Some(b) => a.boolean(&b, OpType::Add),
                        None => a,
                    });
                }
                level = next;
            }
            level.pop().unwrap_or_else(Manifold::empty)
        })
        .collect();
    match joined.len() {
        0 => Manifold::empty(),
        1 => joined.into_iter().next().unwrap_or_else(Manifold::empty),
        _ => Manifold::compose(&joined),
    }
}

impl Options {
    fn check(&self) -> Result<(), FabError> {
        let range = |option: OptionName, value: f64, lo: f64, hi: f64| {
            if value.is_finite() && (lo..=hi).contains(&value) {
                Ok(())
            } else {
                Err(FabError::Option { option, value, lo, hi })
            }
        };
        range(OptionName::Wall, self.wall, 0.8, 20.0)?;
        for b in self.bed {
            range(OptionName::Bed, b, 1.0, 3000.0)?;
        }
        range(OptionName::TubeLength, self.tube.length, 1.0, 5000.0)?;
        range(OptionName::TubeDiameter, self.tube.diameter, 1.0, 1000.0)?;
        range(OptionName::Clearance, self.tube.clearance, 0.0, 20.0)?;
        range(OptionName::RibSpacing, self.rib_spacing, 20.0, 2000.0)?;
        if self.bed.iter().any(|&b| b - 1.0 < MIN_CELL) {
            return Err(FabError::BedTooSmall(format!(
                "a bed of {} x {} x {} mm is too small for any cut: every part needs at least {MIN_CELL} mm each way (a joint's bulkheads and a bay between them), {:.0} mm more than its smallest side",
                self.bed[0],
                self.bed[1],
                self.bed[2],
                MIN_CELL + 1.0 - self.bed.iter().copied().fold(f64::MAX, f64::min)
            )));
        }
        range(OptionName::Resolution, self.resolution, 1.0, 20.0)
    }
}

/// The parts of `hull` (metres, as designs make them) for `options`.
pub fn fabricate(hull: &TriMesh, options: &Options) -> Result<Kit, FabError> {
    options.check()?;
    let o = options;
    let points: Vec<[f64; 3]> = hull.positions.iter().map(|p| p.map(|c| c as f64 * 1000.0)).collect();
    if points.iter().flatten().any(|c| !c.is_finite()) {
        return Err(FabError::NotManifold("a vertex is not finite".into()));
    }
    let solid = to_manifold(&points, &hull.triangles);
    let solid = checked(solid, "the hull").map_err(|e| FabError::NotManifold(e.to_string()))?;
    if solid.volume() <= 0.0 {
        return Err(FabError::NotManifold("it encloses no volume".into()));
    }
    let (lo, hi) = field::bounds(&points);
    let field = HullField::new(&points, &hull.triangles, grid_step(lo, hi, o.resolution))
        .ok_or_else(|| FabError::NotManifold("its triangles cannot be indexed".into()))?;

    // A wall as thick as the largest ball inside leaves no inside at all.
    let deepest = field.deepest();
    if o.wall + o.resolution >= deepest {
        let max_wall = (deepest - o.resolution).max(0.0);
        return Err(FabError::WallTooThick { wall: o.wall, thickest: 2.0 * deepest, max_wall });
    }

    // The tube along x through the middle of the hull's box, as the designer places it, slid
    // along its axis (by up to a tenth of the hull's length) to where it fits, if it does not.
    let mut centre = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
    let room_r = 0.5 * o.tube.diameter + o.tube.clearance;
    let half_room = 0.5 * o.tube.length + o.tube.clearance;
    let reach = 0.1 * (hi[0] - lo[0]);
    let slides = (0..=40).map(|i| reach * (i as f64 / 40.0)).flat_map(|d| [d, -d]);
    let mut best: Option<FabError> = None;
    for slide in slides {
        let at = [centre[0] + slide, centre[1], centre[2]];
        let tube = (at, room_r, [at[0] - half_room, at[0] + half_room]);
        match room_check(&field, o, tube, lo[0], RoomSampling::Coarse) {
            Ok(()) => {
                centre = at;
                best = None;
                break;
            }
            Err(e) => {
                // Keep the place it misses by least, for the message.
                let beaten = |kept: &FabError| matches!((kept, &e), (FabError::TubeDoesNotFit { by: a, .. }, FabError::TubeDoesNotFit { by: n, .. }) if n < a);
                if best.as_ref().is_none_or(beaten) {
                    best = Some(e);
                }
            }
        }
    }
    if let Some(e) = best {
        return Err(e);
    }
    let room = [centre[0] - half_room, centre[0] + half_room];

    // The samples that placed the tube can miss a bump between them: the room's surface is
    // held to the wall again, densely (the exact distance 1 mm apart along it and 1.8 mm around
    // the paper's tube), with the 0.05 mm that the room's 96-gon and the meshes may differ by.
    room_check(&field, o, (centre, room_r, room), lo[0], RoomSampling::Dense)?;
    let room_cylinder = rod(0, centre, room_r, room[0], room[1], 96);
    // The room joins the cavity: where the level set's facets, chords of its curved surface,
    // cut a few hundredths of a millimetre into the room, the room wins (its wall is the one
    // just checked).
    let (offset, pockets) = cavity_of(&solid, &field, o, deepest)?;
    let cavity = checked(offset.boolean(&room_cylinder, OpType::Add), "the cavity with the tube's room")?;
    let cavity_mesh = to_part_mesh(&cavity);
    // The cavity is inside the hull throughout: the shell between them needs no boolean to be
    // measured.
    let shell_volume = solid.volume() - cavity.volume();

    let cells = bed_cells(o, lo, hi, centre[2])?;
    let seam = centre[2];
    let inside = |p: [f64; 3], margin: f64| field.exact(p) >= o.wall + margin;
    let out_of_room = |p: [f64; 3], margin: f64| {
        p[0] < room[0] - margin
            || p[0] > room[1] + margin
            || (p[1] - centre[1]).hypot(p[2] - centre[2]) >= room_r + margin
    };

    // Bulkheads: a pair at every cut (one each side), and saddles along the tube.
    let mut plates: Vec<Plate> = Vec::new();
    for (axis, c) in cells.planes(seam) {
        plates.push(Plate { axis, from: c - PLATE, to: c + PLATE, joint: true });
    }
    let mut saddles: Vec<f64> = cells.cuts[0].iter().copied().filter(|&c| c > room[0] && c < room[1]).collect();
    for x in [room[0] + 2.0 * PLATE, room[1] - 2.0 * PLATE] {
        if saddles.iter().all(|s| (s - x).abs() > 4.0 * PLATE) {
            saddles.push(x);
        }
    }
    saddles.sort_by(f64::total_cmp);
    let mut filled = vec![saddles[0]];
    for &s in &saddles[1..] {
        let last = *filled.last().unwrap_or(&s);
        let n = ((s - last) / o.rib_spacing).ceil().max(1.0) as usize;
        for k in 1..n {
            filled.push(last + (s - last) * k as f64 / n as f64);
        }
        filled.push(s);
    }
    for &x in &filled {
        if !cells.cuts[0].contains(&x) {
            plates.push(Plate { axis: 0, from: x - 0.5 * PLATE, to: x + 0.5 * PLATE, joint: false });
        }
    }

    // Flood holes through each bulkhead and dowel holes through each joint's pair, per half.
    let mut cutters: Vec<Manifold> = Vec::new();
    // What stays solid inside the cavity: the bulkheads and the boss columns.
    let mut inserts: Vec<Manifold> = Vec::new();
    let mut dowels = 0;
    let mut slabs: Vec<Manifold> = Vec::new();
    let planes = cells.planes(seam);
    for plate in &plates {
        let mid = 0.5 * (plate.from + plate.to);
        let mut holes: Vec<[f64; 3]> = Vec::new();
        slabs.push(slab(plate.axis, plate.from, plate.to, lo, hi));
        for half in [Half::Top, Half::Bottom] {
            let candidates = plane_points(plate.axis, mid, lo, hi, 8.0, |p| {
                (if half == Half::Top { p[2] > seam + 6.0 } else { p[2] < seam - 6.0 })
                    && inside(p, 0.5 * FLOOD_HOLE + 3.0)
                    && out_of_room(p, 0.5 * FLOOD_HOLE + 3.0)
            });
            // Two in every cell the bulkhead crosses, so no cell's bay is closed off.
            let mut by_cell: Vec<([usize; 3], Vec<[f64; 3]>)> = Vec::new();
            for p in candidates {
                let key = cell_of(&planes, p);
                match by_cell.iter_mut().find(|(k, _)| *k == key) {
                    Some((_, v)) => v.push(p),
                    None => by_cell.push((key, vec![p])),
                }
            }
            let floods: Vec<[f64; 3]> = by_cell.iter().flat_map(|(_, c)| spread(c, 2, 3.0 * FLOOD_HOLE, &[])).collect();
            // Inside the cavity by more than their radius: they cut the bulkhead only.
            for p in &floods {
                cutters.push(rod(plate.axis, *p, 0.5 * FLOOD_HOLE, plate.from - 1.0, plate.to + 1.0, 16));
            }
            holes.extend(floods.iter().copied());
            if plate.joint {
                let r = 0.5 * DOWEL.0 + 0.1;
                let pins: Vec<[f64; 3]> = plane_points(plate.axis, mid, lo, hi, 4.0, |p| {
                    (if half == Half::Top { p[2] > seam + r + 2.0 } else { p[2] < seam - r - 2.0 })
                        && inside(p, r + 2.0)
                        && out_of_room(p, r + 2.0)
                });
                let pins = spread(&pins, 2, 6.0 * DOWEL.0, &holes);
                for p in &pins {
                    cutters.push(rod(plate.axis, *p, r, plate.from - 0.01, plate.to + 0.01, 16));
                }
                dowels += pins.len();
            }
        }
    }
    inserts.extend(slabs);

    // Screw bosses across the seam: beside the tube and on a grid where the cavity is tall
    // enough on both sides of the seam for the screw.
    let screw = o.screw.sizes();
    let boss_r = 0.5 * o.screw.boss();
    let mut bosses: Vec<[f64; 2]> = Vec::new();
    let near_plate = |x: f64, y: f64, r: f64| {
        plates.iter().any(|p| {
            let c = [x, y, seam][p.axis];
            c > p.from - r - 1.0 && c < p.to + r + 1.0
        })
    };
    let height = |x: f64, y: f64, dir: f64| {
        // How far the cavity goes up (dir 1) or down (-1) from the seam at (x, y).
        let mut z = 0.0;
        while z < hi[2] - lo[2] && field.exact([x, y, seam + dir * z]) > o.wall {
            z += 1.0;
        }
        z
    };
    let mut grid_y: Vec<f64> = vec![centre[1] - room_r - boss_r - 0.5, centre[1] + room_r + boss_r + 0.5];
    let mut y = centre[1] + room_r + boss_r + BOSS_SPACING;
    while y < hi[1] {
        grid_y.push(y);
        grid_y.push(2.0 * centre[1] - y);
        y += BOSS_SPACING;
    }
    let mut x = lo[0] + 30.0;
    while x < hi[0] - 30.0 {
        for &y in &grid_y {
            let p = [x, y, seam];
            let ok = inside(p, boss_r.min(3.0))
                && out_of_room(p, boss_r + 0.5)
                && !near_plate(x, y, boss_r)
                && height(x, y, 1.0) >= 12.0
                && height(x, y, -1.0) >= 0.6 * screw.length
                && bosses.iter().all(|b| (b[0] - x).hypot(b[1] - y) > 40.0);
            if ok {
                bosses.push([x, y]);
            }
        }
        x += BOSS_SPACING;
    }
    let columns: Vec<Manifold> =
        bosses.iter().map(|b| rod(2, [b[0], b[1], seam], boss_r, lo[2] - 1.0, hi[2] + 1.0, 24)).collect();
    inserts.extend(columns);
    for b in &bosses {
        let at = [b[0], b[1], seam];
        cutters.push(rod(2, at, 0.5 * screw.clearance_hole, seam - 0.01, hi[2] + 1.0, 16));
        cutters.push(rod(2, at, 0.5 * screw.head + 0.5, seam + 10.0, hi[2] + 1.0, 24));
        cutters.push(rod(2, at, 0.5 * screw.pilot_hole, seam - (screw.length - 10.0) - 1.0, seam + 0.01, 16));
    }

    // Flood holes at the cavity's lowest point in each cell of the bottom half, vents at the
    // highest in each cell of the top half.
    let r_hole = 0.5 * FLOOD_HOLE;
    let (mut flood_holes, mut vent_holes) = (Vec::new(), Vec::new());
    let edges_x = edges(&cells.cuts[0], lo[0], hi[0]);
    let edges_y = edges(&cells.cuts[1], lo[1], hi[1]);
    for wx in edges_x.windows(2) {
        for wy in edges_y.windows(2) {
            let clear = |p: &[f64; 3]| {
                p[0] > wx[0] + PLATE + r_hole + 1.0
                    && p[0] < wx[1] - PLATE - r_hole - 1.0
                    && p[1] > wy[0] + PLATE + r_hole + 1.0
                    && p[1] < wy[1] - PLATE - r_hole - 1.0
                    && !near_plate(p[0], p[1], r_hole)
                    && out_of_room(*p, r_hole + 1.0)
                    && bosses.iter().all(|b| (b[0] - p[0]).hypot(b[1] - p[1]) > boss_r + r_hole + 1.0)
            };
            let cell: Vec<&[f64; 3]> = cavity_mesh.positions.iter().filter(|p| clear(p)).collect();
            let lowest = cell.iter().filter(|p| p[2] < seam).min_by(|a, b| a[2].total_cmp(&b[2]));
            let highest = cell.iter().filter(|p| p[2] > seam).max_by(|a, b| a[2].total_cmp(&b[2]));
            if let Some(p) = lowest {
                cutters.push(rod(2, **p, r_hole, lo[2] - 1.0, p[2] + r_hole, 16));
                flood_holes.push([p[0], p[1]]);
            }
            if let Some(p) = highest {
                cutters.push(rod(2, **p, r_hole, p[2] - r_hole, hi[2] + 1.0, 16));
                vent_holes.push([p[0], p[1]]);
            }
        }
    }

    cutters.push(room_cylinder);
    // The hull minus the cavity with the bulkheads and bosses carved out of it: every surface
    // the booleans meet crosses the others (a union of the shell with bulkheads clipped to the
    // hull would meet the hull's own surface twice, and gave edges through other triangles).
    let carved = checked(cavity.difference(&union(inserts)), "the cavity around the bulkheads and bosses")?;
    let assembled = checked(solid.difference(&carved), "the shell with its bulkheads and bosses")?;
    let assembled = checked(assembled.difference(&union(cutters)), "the holes")?;
    let assembled_volume = assembled.volume();

    // The halves are cut apart and into their cells, and each cell's bodies made parts, on
    // a thread each where the `parallel` feature gives threads.
    let half_parts = |half: Half| -> Result<HalfParts, FabError> {
        let piece = match half {
            Half::Top => assembled.trim_by_plane(V::new(0.0, 0.0, 1.0), seam),
            Half::Bottom => assembled.trim_by_plane(V::new(0.0, 0.0, -1.0), -seam),
        };
        let z_edges = match half {
            Half::Top => edges(&cells.cuts[2].iter().map(|c| seam + c).collect::<Vec<_>>(), seam, hi[2]),
            Half::Bottom => edges(&cells.cuts[2].iter().rev().map(|c| seam - c).collect::<Vec<_>>(), lo[2], seam),
        };
        let mut cut = HalfParts { parts: Vec::new(), sealed: 0, slivers: (0, 0.0) };
        for (i, along_x) in slices(&piece, 0, &edges_x).iter().enumerate() {
            for (j, along_y) in slices(along_x, 1, &edges_y).iter().enumerate() {
                for (k, cell) in slices(along_y, 2, &z_edges).into_iter().enumerate() {
                    let cell = checked(cell, "a cut")?;
                    let bodies = bodies_of(&cell);
                    cut.sealed += bodies.voids;
                    cut.slivers = (cut.slivers.0 + bodies.slivers.0, cut.slivers.1 + bodies.slivers.1);
                    for (n, bit) in bodies.parts.iter().enumerate() {
                        let name = match n {
                            0 => format!("{}-x{i}-y{j}-z{k}", half_name(half)),
                            _ => format!("{}-x{i}-y{j}-z{k}-{}", half_name(half), n + 1),
                        };
                        cut.parts.push(make_part(name, half, [i, j, k], bit, o.bed));
                    }
                }
            }
        }
        Ok(cut)
    };
    #[cfg(feature = "parallel")]
    let (top, bottom) = rayon::join(|| half_parts(Half::Top), || half_parts(Half::Bottom));
    #[cfg(not(feature = "parallel"))]
    let (top, bottom) = (half_parts(Half::Top), half_parts(Half::Bottom));
    let (top, bottom) = (top?, bottom?);
    let sealed = top.sealed + bottom.sealed;
    let slivers = (top.slivers.0 + bottom.slivers.0, top.slivers.1 + bottom.slivers.1);
    let parts: Vec<Part> = top.parts.into_iter().chain(bottom.parts).collect();
    if parts.len() > MAX_PARTS {
        return Err(FabError::BedTooSmall(format!(
            "a bed of {} x {} x {} mm cuts this hull into {} parts, more than {MAX_PARTS}",
            o.bed[0],
            o.bed[1],
            o.bed[2],
            parts.len()
        )));
    }
    Ok(Kit {
        options: *o,
        parts,
        assembled_volume,
        tube_axis: [
            [room[0] + o.tube.clearance, centre[1], centre[2]],
            [room[1] - o.tube.clearance, centre[1], centre[2]],
        ],
        seam_z: seam,
        saddles: filled,
        cells,
        bosses,
        flood_holes,
        vent_holes,
        dowels,
        solid_pockets: pockets,
        sealed_voids: sealed,
        slivers,
        shell_volume,
    })
}

/// How much further in than the wall the inner offset is extracted (mm), so that its facets,
/// chords of the level surface, do not come nearer the hull than the wall where it curves away
/// from them. Measured on the 9-degree optimum, the hull's exact distance at five points of
/// every cavity triangle for a 2.5 mm wall: at the default 6 mm resolution the nearest is 2.43
/// mm, one point in 10^4 nearer than 2.54, one in 10^3 nearer than 2.59; the 4 mm level set
/// with 0.1 mm, as before, gave 2.30 / 2.53 / 2.57 (0.1 mm at 6 mm: 2.38 / 2.49 / 2.54). The
/// parts weigh 0.7 % more for it.
pub const OFFSET_MARGIN: f64 = 0.15;

/// The inner offset: its largest piece is the cavity; smaller closed pieces stay solid (their
/// count and volume in cm^3 are returned beside it). Extracted [`OFFSET_MARGIN`] further in
/// than the wall.
fn cavity_of(
    solid: &Manifold,
    field: &HullField,
    o: &Options,
    deepest: f64,
) -> Result<(Manifold, (usize, f64)), FabError> {
    let level = o.wall + OFFSET_MARGIN;
    let offset = Manifold::level_set_with_tolerance(
        |p: V| field.near([p.x, p.y, p.z], level),
        solid.bounding_box(),
        o.resolution,
        level,
        0.02,
    );
    let offset = checked(offset, "the inner offset")?;
    let mut pieces = offset.decompose();
    pieces.sort_by(|a, b| b.volume().total_cmp(&a.volume()));
    let cavity = pieces.first().cloned().ok_or(FabError::WallTooThick {
        wall: o.wall,
        thickest: 2.0 * deepest,
        max_wall: (deepest - o.resolution).max(0.0),
    })?;
    let pockets = (pieces.len() - 1, pieces.iter().skip(1).map(|p| p.volume()).sum::<f64>() / 1000.0);
    Ok((cavity, pockets))
}

/// Which cell of the cut planes `p` is in (per axis, how many planes lie below it).
fn cell_of(planes: &[(usize, f64)], p: [f64; 3]) -> [usize; 3] {
    [0, 1, 2].map(|axis| planes.iter().filter(|&&(a, c)| a == axis && c < p[axis]).count())
}

/// The distance grid's step: four mesh cells, or less on a hull so small that fewer than six
/// steps would span its thinnest side.
fn grid_step(lo: [f64; 3], hi: [f64; 3], resolution: f64) -> f64 {
    let thinnest = (0..3).map(|k| hi[k] - lo[k]).fold(f64::MAX, f64::min);
    (4.0 * resolution).min(thinnest / 6.0).max(0.1)
}

/// The hull (mm) and its cavity, the inner offset by `options.wall` that [`fabricate`] cuts
/// out of it: the inputs of the shell's boolean, for comparing geometry kernels on them.
pub fn hull_and_cavity(hull: &TriMesh, options: &Options) -> Result<(PartMesh, PartMesh), FabError> {
    options.check()?;
    let points: Vec<[f64; 3]> = hull.positions.iter().map(|p| p.map(|c| c as f64 * 1000.0)).collect();
    let solid =
        checked(to_manifold(&points, &hull.triangles), "the hull").map_err(|e| FabError::NotManifold(e.to_string()))?;
    let (lo, hi) = field::bounds(&points);
    let field = HullField::new(&points, &hull.triangles, grid_step(lo, hi, options.resolution))
        .ok_or_else(|| FabError::NotManifold("its triangles cannot be indexed".into()))?;
    let (cavity, _) = cavity_of(&solid, &field, options, field.deepest())?;
    Ok((to_part_mesh(&solid), to_part_mesh(&cavity)))
}

/// A bulkhead across `axis` from `from` to `to`; a joint's pair is one plate across its cut.
struct Plate {
    axis: usize,
    from: f64,
    to: f64,
    joint: bool,
}

fn half_name(half: Half) -> &'static str {
    match half {
        Half::Top => "top",
        Half::Bottom => "bottom",
    }
}

/// The cell edges: the box's ends with the cuts between.
fn edges(cuts: &[f64], lo: f64, hi: f64) -> Vec<f64> {
    let mut e = vec![lo - 1.0];
    e.extend(cuts.iter().copied());
    e.push(hi + 1.0);
    e
}

/// `m` cut across `axis` at the inner `edges` (the first and last are its ends), in order:
/// each cut splits only what is left beyond the last one.
fn slices(m: &Manifold, axis: usize, edges: &[f64]) -> Vec<Manifold> {
    let mut n = [0.0; 3];
    n[axis] = 1.0;
    let mut out = Vec::new();
    let mut rest = m.clone();
    for &c in &edges[1..edges.len() - 1] {
        // Manifold's half-space is a box around the part: a plane beyond the part's own box
        // would not cut it right, so those are decided here.
        let b = rest.bounding_box();
        let (lo, hi) = ([b.min.x, b.min.y, b.min.z][axis], [b.max.x, b.max.y, b.max.z][axis]);
        if rest.is_empty() || c >= hi {
            out.push(std::mem::replace(&mut rest, Manifold::empty()));
        } else if c <= lo {
            out.push(Manifold::empty());
        } else {
            let (beyond, before) = rest.split_by_plane(v(n), c);
            out.push(before);
            rest = beyond;
        }
    }
    out.push(rest);
    out
}

/// Points on the plane `axis = at` over the box, `step` apart, where `keep` holds.
fn plane_points(
    axis: usize,
    at: f64,
    lo: [f64; 3],
    hi: [f64; 3],
    step: f64,
    keep: impl Fn([f64; 3]) -> bool,
) -> Vec<[f64; 3]> {
    let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
    let mut out = Vec::new();
    let mut u = lo[a] + 0.5 * step;
    while u < hi[a] {
        let mut w = lo[b] + 0.5 * step;
        while w < hi[b] {
            let mut p = [0.0; 3];
            p[axis] = at;
            p[a] = u;
            p[b] = w;
            if keep(p) {
                out.push(p);
            }
            w += step;
        }
        u += step;
    }
    out
}

/// Up to `n` of `points` far apart (each next one the farthest from those chosen), none within
/// `gap` of another or of `avoid`.
fn spread(points: &[[f64; 3]], n: usize, gap: f64, avoid: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let dist =
        |a: &[f64; 3], b: &[f64; 3]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    let count = points.len().max(1) as f64;
    let middle = [0, 1, 2].map(|k| points.iter().map(|p| p[k]).sum::<f64>() / count);
    let mut chosen: Vec<[f64; 3]> = Vec::new();
    while chosen.len() < n {
        let best = points.iter().filter(|p| avoid.iter().chain(&chosen).all(|q| dist(p, q) >= gap)).max_by(|a, b| {
            // The first: the one nearest the points' middle; then the farthest from those chosen.
            let score = |p: &[f64; 3]| match chosen.is_empty() {
                true => -dist(p, &middle),
                false => chosen.iter().map(|q| dist(p, q)).fold(f64::MAX, f64::min),
            };
            score(a).total_cmp(&score(b))
        });
        match best {
            Some(p) => chosen.push(*p),
            None => break,
        }
    }
    chosen
}

/// How densely [`room_check`] samples the tube's room.
#[derive(Clone, Copy)]
enum RoomSampling {
    /// Every 8 mm along it, 10 degrees around, at its radius, half of it and on the axis: the
    /// test by which the tube is slid to where it fits.
    Coarse,
    /// Its surface 1 mm apart along it and 192 around, and its end caps, within the 0.05 mm that
    /// the room's 96-gon and the meshes may differ by: the placed tube checked again.
    Dense,
}

/// Fails where the tube's room, the cylinder of radius `r` along x through `centre` over
/// `room` (the tube widened by the clearance), comes nearer the hull than the wall at the
/// points of `sampling`, saying by how much and where (from `nose`).
fn room_check(
    field: &HullField,
    o: &Options,
    (centre, r, room): ([f64; 3], f64, [f64; 2]),
    nose: f64,
    sampling: RoomSampling,
) -> Result<(), FabError> {
    let length = room[1] - room[0];
    let station = |i: usize, of: usize| room[0] + length * i as f64 / of as f64;
    let (points, tolerance): (Box<dyn Iterator<Item = [f64; 3]>>, f64) = match sampling {
        RoomSampling::Coarse => {
            let steps = length.div_euclid(8.0).max(2.0) as usize;
            let points = (0..=steps).flat_map(move |i| {
                (0..36).flat_map(move |a| {
                    [r, 0.5 * r, 0.0].map(|radius| around_axis(centre, station(i, steps), radius, a, 36))
                })
            });
            (Box::new(points), 0.0)
        }
        RoomSampling::Dense => {
            let (along, around) = ((length.ceil() as usize).max(2), 192);
            let side = (0..=along)
                .flat_map(move |i| (0..around).map(move |a| around_axis(centre, station(i, along), r, a, around)));
            let caps = room.into_iter().flat_map(move |x| {
                (0..=8).flat_map(move |k| {
                    (0..around).step_by(4).map(move |a| around_axis(centre, x, r * k as f64 / 8.0, a, around))
                })
            });
            (Box::new(side.chain(caps)), 0.05)
        }
    };
    match shortfall(field, o.wall, points, nose) {
        (by, at) if by > tolerance => Err(tube_does_not_fit(o, by, at)),
        _ => Ok(()),
    }
}

/// The point `radius` from the x axis through `centre` at `x`, `a` steps of `of` around.
fn around_axis(centre: [f64; 3], x: f64, radius: f64, a: usize, of: usize) -> [f64; 3] {
    let t = a as f64 * std::f64::consts::TAU / of as f64;
    [x, centre[1] + radius * t.cos(), centre[2] + radius * t.sin()]
}

/// How much nearer the hull than `wall` the worst of `points` is (mm; negative where all are
/// farther), and its x from `nose`.
fn shortfall(field: &HullField, wall: f64, points: impl Iterator<Item = [f64; 3]>, nose: f64) -> (f64, f64) {
    points.map(|p| (wall - field.exact(p), p[0] - nose)).max_by(|a, b| a.0.total_cmp(&b.0)).unwrap_or((f64::MIN, 0.0))
}

fn tube_does_not_fit(o: &Options, by: f64, at: f64) -> FabError {
    FabError::TubeDoesNotFit {
        diameter: o.tube.diameter,
        length: o.tube.length,
        clearance: o.tube.clearance,
        wall: o.wall,
        by,
        at,
    }
}

/// The cuts that make every cell fit the bed in one orientation (the bed's axes matched to the
/// hull's in the order that needs the fewest parts).
fn bed_cells(o: &Options, lo: [f64; 3], hi: [f64; 3], seam: f64) -> Result<Cells, FabError> {
    let extent = [hi[0] - lo[0] + 2.0, hi[1] - lo[1] + 2.0, (hi[2] - seam).max(seam - lo[2]) + 1.0];
    let perms = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
    let mut best: Option<([usize; 3], [usize; 3])> = None;
    for perm in perms {
        let room = perm.map(|b| o.bed[b] - 1.0);
        if room.iter().any(|&r| r < MIN_CELL) {
            continue;
        }
        let n = [0, 1, 2].map(|k| (extent[k] / room[k]).ceil().max(1.0) as usize);
        if best.is_none_or(|(_, m)| n.iter().product::<usize>() < m.iter().product()) {
            best = Some((perm, n));
        }
    }
    let Some((_, n)) = best else {
        return Err(FabError::BedTooSmall(format!(
            "a bed of {} x {} x {} mm is too small for any cut: every part needs at least {MIN_CELL} mm each way (a joint's bulkheads and a bay between them)",
            o.bed[0], o.bed[1], o.bed[2]
        )));
    };
    if 2 * n.iter().product::<usize>() > MAX_PARTS {
        return Err(FabError::BedTooSmall(format!(
            "a bed of {} x {} x {} mm would cut this hull into at least {} parts, more than {MAX_PARTS}",
            o.bed[0],
            o.bed[1],
            o.bed[2],
            2 * n.iter().product::<usize>()
        )));
    }
    let start = [lo[0] - 1.0, lo[1] - 1.0, 0.0];
    let cuts = [0, 1, 2].map(|k| (1..n[k]).map(|i| start[k] + extent[k] * i as f64 / n[k] as f64).collect::<Vec<_>>());
    Ok(Cells { cuts })
}

/// One half's parts, and what its cuts found.
struct HalfParts {
    parts: Vec<Part>,
    sealed: usize,
    slivers: (usize, f64),
}

/// What a cell holds: its separate bodies, largest first, each with the voids it encloses
/// (Manifold's components are surfaces: a closed void's inner surface comes out as a component
/// of its own, inside out), how many such voids there were, and the slivers left out.
struct Bodies {
    parts: Vec<Manifold>,
    voids: usize,
    /// Pieces smaller than [`SLIVER`], no part anyone prints: how many, and their signed volume
    /// (mm^3; an inside-out one is a void left filled).
    slivers: (usize, f64),
}

fn bodies_of(cell: &Manifold) -> Bodies {
    let (pieces, slivers): (Vec<Manifold>, Vec<Manifold>) =
        cell.decompose().into_iter().partition(|b| b.volume().abs() > SLIVER);
    let slivers = (slivers.len(), slivers.iter().map(Manifold::volume).sum());
    let (mut solids, voids): (Vec<Manifold>, Vec<Manifold>) = pieces.into_iter().partition(|b| b.volume() > 0.0);
    solids.sort_by(|a, b| b.volume().total_cmp(&a.volume()));
    let mut groups: Vec<Vec<Manifold>> = solids.into_iter().map(|s| vec![s]).collect();
    let mut count = 0;
    for void in voids {
        // An inside-out piece is the surface of a void in the body around it.
        let probe = to_part_mesh(&void).positions.first().copied();
        if let Some(g) = groups.iter_mut().find(|g| probe.is_some_and(|p| contains(&g[0], p))) {
            g.push(void);
            count += 1;
        }
    }
    let parts = groups.into_iter().map(|g| if g.len() == 1 { g[0].clone() } else { Manifold::compose(&g) }).collect();
    Bodies { parts, voids: count, slivers }
}

/// Whether `p` is inside the closed body `m` (a ray along +x crosses its surface an odd number
/// of times; the ray is nudged off the axes so it meets no edge exactly).
fn contains(m: &Manifold, p: [f64; 3]) -> bool {
    let b = m.bounding_box();
    if p[0] < b.min.x || p[0] > b.max.x || p[1] < b.min.y || p[1] > b.max.y || p[2] < b.min.z || p[2] > b.max.z {
        return false;
    }
    let end = V::new(b.max.x + 10.0, p[1] + 1.234e-4, p[2] + 2.345e-4);
    m.ray_cast(V::new(p[0], p[1] + 1.234e-4, p[2] + 2.345e-4), end).len() % 2 == 1
}

/// The 24 rotations by quarter turns.
fn rotations() -> Vec<[[i8; 3]; 3]> {
    let mut out = Vec::new();
    for perm in [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] {
        for signs in 0..8 {
            let mut r = [[0i8; 3]; 3];
            for row in 0..3 {
                r[row][perm[row]] = if signs >> row & 1 == 1 { -1 } else { 1 };
            }
            let det = r[0][0] as i32 * (r[1][1] as i32 * r[2][2] as i32 - r[1][2] as i32 * r[2][1] as i32)
                - r[0][1] as i32 * (r[1][0] as i32 * r[2][2] as i32 - r[1][2] as i32 * r[2][0] as i32)
                + r[0][2] as i32 * (r[1][0] as i32 * r[2][1] as i32 - r[1][1] as i32 * r[2][0] as i32);
            if det == 1 {
                out.push(r);
            }
        }
    }
    out
}

/// `mesh` with every edge shorter than `tolerance` collapsed (its ends made one) and the
/// triangles that lose a corner dropped. Manifold's booleans leave slivers (edges of 1e-9 to
/// 1e-7 mm; 2-4 collapsed triangles in each STL of the myring torpedo's 10 parts) whose ends an
/// STL's f32 makes one vertex; `Manifold::simplify(1e-3)` left some of them and reduced some
/// parts to nothing. Only edges are collapsed, never vertices
/// that are merely near (two sheets of a thin cut may come that close without touching).
fn collapse_short_edges(mesh: PartMesh, tolerance: f64) -> PartMesh {
    let mut sets = DisjointSets::new(mesh.positions.len());
    let p = &mesh.positions;
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            if (0..3).map(|c| (p[a][c] - p[b][c]).powi(2)).sum::<f64>() < tolerance * tolerance {
                sets.join(a, b);
            }
        }
    }
    // Kept vertices renumbered in order, each group at its lowest-numbered vertex.
    let mut new_index = vec![u32::MAX; p.len()];
    let mut positions = Vec::with_capacity(p.len());
    for i in 0..p.len() {
        let r = sets.find(i);
        if new_index[r] == u32::MAX {
            new_index[r] = positions.len() as u32;
            positions.push(p[r]);
        }
    }
    let triangles = mesh
        .triangles
        .iter()
        .map(|t| t.map(|i| new_index[sets.find(i as usize)]))
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect::<Vec<_>>();
    // A collapse next to a sliver can fold two triangles onto each other, face to face (the
    // same corners, opposite ways round): a fin of no volume, which goes.
    let key = |t: &[u32; 3]| {
        let mut k = *t;
        k.sort_unstable();
        k
    };
    let mut count: std::collections::HashMap<[u32; 3], u32> = std::collections::HashMap::new();
    for t in &triangles {
        *count.entry(key(t)).or_insert(0) += 1;
    }
    let triangles = triangles.into_iter().filter(|t| count[&key(t)] == 1).collect();
    PartMesh { positions, triangles }
}

/// Whether `printed`, written as the part's STL and read back, has every triangle and is a
/// closed manifold.
fn stl_reads_back(printed: &PartMesh) -> bool {
    let bytes = formats::write_stl_binary(&printed.to_trimesh(), Units::Millimetres);
    formats::parse_stl(&bytes, Units::Millimetres).is_ok_and(|read| {
        read.triangles.len() == printed.triangles.len()
            && PartMesh { positions: vec![[0.0; 3]; read.positions.len()], triangles: read.triangles }
                .is_closed_manifold()
    })
}

fn make_part(name: String, half: Half, cell: [usize; 3], m: &Manifold, bed: [f64; 3]) -> Part {
    // Slivers collapsed where that keeps the part closed; where the part's surface touches
    // itself (two sheets Manifold keeps apart by index at one point), collapsing joins the
    // sheets at an edge, and the part stays as Manifold made it.
    let raw = to_part_mesh(m);
    let collapsed = collapse_short_edges(raw.clone(), SHORT_EDGE);
    let assembled = if collapsed.is_closed_manifold() { collapsed } else { raw };
    let [lo, hi] = assembled.bounds();
    let size = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    // The seam face down where the part fits that way (the top half as it is, the bottom half
    // turned over), else the first quarter-turn rotation that fits.
    let down = match half {
        Half::Top => 1,
        Half::Bottom => -1,
    };
    let fits = |r: &[[i8; 3]; 3]| {
        (0..3).all(|row| (0..3).map(|c| (r[row][c] as f64).abs() * size[c]).sum::<f64>() <= bed[row])
    };
    let all = rotations();
    let rotation = all.iter().filter(|r| fits(r)).max_by_key(|r| (r[2][2] == down, r[0][0] == 1)).copied().unwrap_or([
        [1, 0, 0],
        [0, 1, 0],
        [0, 0, 1],
    ]);
    let turned = Placement { rotation, offset: [0.0; 3] };
    let (tlo, _) = field::bounds(&assembled.positions.iter().map(|&p| turned.apply(p)).collect::<Vec<_>>());
    let placement = Placement { rotation, offset: tlo.map(|c| -c) };
    let printed_hi = field::bounds(&assembled.positions.iter().map(|&p| placement.apply(p)).collect::<Vec<_>>()).1;
    let checks = PartChecks {
        closed_manifold: assembled.is_closed_manifold(),
        stl_manifold: stl_reads_back(&PartMesh {
            positions: assembled.positions.iter().map(|&p| placement.apply(p)).collect(),
            triangles: assembled.triangles.clone(),
        }),
        fits_bed: (0..3).all(|k| printed_hi[k] <= bed[k] + 1e-6),
    };
    Part { name, half, cell, volume: m.volume(), assembled, placement, checks }
}
