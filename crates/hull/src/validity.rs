//! Is a mesh a hull that can be simulated and printed?
//!
//! Closed, edge-manifold, vertex-manifold, consistently and outwardly oriented, free of
//! self-intersections, with positive volume. The self-intersection test is ours (a uniform grid
//! broad phase and edge-through-triangle tests, about a hundred lines) rather than a geometry
//! crate, so that the check runs in the browser without pulling a physics engine into the wasm.

use std::collections::HashMap;

use crate::mesh::{cross, dot, sub, TriMesh, Vec3};

/// The broad phase's grid holds at most this many cells a triangle (plus a few thousand); the
/// base shapes' meshes take 0.3-1.5.
const MAX_CELLS_PER_TRIANGLE: u64 = 16;

/// Why a mesh is not a valid hull.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Invalid {
    /// No triangles at all.
    #[error("mesh is empty")]
    Empty,
    /// A coordinate is NaN or infinite.
    #[error("vertex {0} has a non-finite coordinate")]
    NonFinite(usize),
    /// A triangle index points past the vertex list, or a triangle repeats a vertex.
    #[error("triangle {0} is degenerate or indexes a missing vertex")]
    BadTriangle(usize),
    /// An edge is used by only one triangle: the surface has a hole.
    #[error("mesh is not closed: {0} boundary edges (e.g. between vertices {1} and {2})")]
    Open(usize, u32, u32),
    /// An edge is shared by more than two triangles.
    #[error("mesh is not manifold: edge between vertices {0} and {1} is shared by {2} triangles")]
    NonManifoldEdge(u32, u32, usize),
    /// The triangles around a vertex form more than one fan.
    #[error("mesh is not manifold at vertex {0} (its triangles form {1} separate fans)")]
    NonManifoldVertex(u32, usize),
    /// Two neighbours traverse their shared edge in the same direction.
    #[error("triangles are inconsistently oriented around edge {0}-{1}")]
    Inconsistent(u32, u32),
    /// The enclosed volume is not positive (the mesh is inside out or flat).
    #[error("enclosed volume is {0:.3e} m^3: the mesh is inside out or flat")]
    NonPositiveVolume(f64),
    /// Two non-adjacent triangles cross.
    #[error("mesh intersects itself (triangles {0} and {1} cross)")]
    SelfIntersecting(usize, usize),
}

/// Checks `mesh` and returns the first reason it is not a valid hull.
pub fn check(mesh: &TriMesh) -> Result<(), Invalid> {
    check_topology(mesh)?;
    check_moved(mesh)
}

/// Closed, manifold and consistently oriented; no geometry beyond finiteness.
pub fn check_topology(mesh: &TriMesh) -> Result<(), Invalid> {
    if mesh.triangles.is_empty() {
        return Err(Invalid::Empty);
    }
    if let Some(i) = mesh.positions.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(Invalid::NonFinite(i));
    }
    let n = mesh.positions.len() as u32;
    // Directed edge -> count; an oriented closed manifold uses each directed edge once and its
    // reverse once.
    let mut directed: HashMap<(u32, u32), usize> = HashMap::with_capacity(mesh.triangles.len() * 3);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if tri.iter().any(|&v| v >= n) || tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
            return Err(Invalid::BadTriangle(t));
        }
        for k in 0..3 {
            *directed.entry((tri[k], tri[(k + 1) % 3])).or_default() += 1;
        }
    }
    let mut boundary = 0;
    let mut first_hole = (0, 0);
    for (&(a, b), &count) in &directed {
        let back = directed.get(&(b, a)).copied().unwrap_or(0);
        if count + back > 2 {
            return Err(Invalid::NonManifoldEdge(a.min(b), a.max(b), count + back));
        }
        if count > 1 {
            return Err(Invalid::Inconsistent(a, b));
        }
        if back == 0 {
            if boundary == 0 {
                first_hole = (a, b);
            }
            boundary += 1;
        }
    }
    if boundary > 0 {
        return Err(Invalid::Open(boundary, first_hole.0, first_hole.1));
    }
    // Vertex manifoldness: around each vertex the "next" map a -> b (from each triangle (v, a, b))
    // must be a single cycle.
    let mut next: HashMap<u32, Vec<(u32, u32)>> = HashMap::new();
    for tri in &mesh.triangles {
        for k in 0..3 {
            next.entry(tri[k]).or_default().push((tri[(k + 1) % 3], tri[(k + 2) % 3]));
        }
    }
    for (&v, fan) in &next {
        let map: HashMap<u32, u32> = fan.iter().copied().collect();
        let mut seen = 0;
        let mut start = fan[0].0;
        let mut cur = start;
        let mut cycles = 1;
        let mut visited = std::collections::HashSet::new();
        loop {
            visited.insert(cur);
            seen += 1;
            cur = map[&cur];
            if cur == start {
                if seen == fan.len() {
                    break;
                }
                cycles += 1;
                match fan.iter().find(|(a, _)| !visited.contains(a)) {
                    Some(&(a, _)) => {
                        start = a;
                        cur = a;
                    }
                    None => break,
                }
            }
        }
        if cycles > 1 {
            return Err(Invalid::NonManifoldVertex(v, cycles));
        }
    }
    Ok(())
}

/// A pair of non-adjacent triangles that cross, if any.
///
/// Broad phase: a uniform grid of cells about twice an average edge, as (cell, triangle)
/// entries bucketed by cell (a counting sort: no hash map), each entry carrying its triangle's
/// box so the pair loop reads memory in order; within a cell, a sweep along x. A pair that
/// shares several cells is tested only in the lowest cell of the overlap of their boxes, so no
/// set of tested pairs is needed. Narrow phase: the boxes, then the planes (a triangle wholly
/// on one side of the other's plane cannot cross it, which rejects nearly every pair on a
/// smooth hull), then the edge-through-triangle tests. The buffers are kept per thread between
/// calls: `eval` and a drag check one mesh after another.
pub fn find_self_intersection(mesh: &TriMesh) -> Option<(usize, usize)> {
    thread_local! {
        static SCRATCH: std::cell::RefCell<Grid> = std::cell::RefCell::default();
    }
    SCRATCH.with(|grid| match grid.try_borrow_mut() {
        Ok(mut grid) => grid.find_crossing_where_possible(mesh),
        Err(_) => Grid::default().find_crossing_where_possible(mesh),
    })
}

/// The broad phase's buffers.
#[derive(Default)]
struct Grid {
    /// The triangles the grid holds.
    ids: Vec<u32>,
    /// The star test's: each vertex's direction from the centre, the triangles facing it, the
    /// direction cells they cover.
    directions: Vec<[f64; 3]>,
    facing_in: Vec<u32>,
    marked: Vec<u32>,
    /// Per triangle: its box in space, and in cells.
    extents: Vec<(Vec3, Vec3)>,
    boxes: Vec<([u16; 3], [u16; 3])>,
    /// Per cell: where its entries end (after the placement).
    ends: Vec<u32>,
    entries: Vec<Entry>,
}

/// A triangle's entry in a grid cell: its box in space and its first cell.
#[derive(Clone, Copy)]
struct Entry {
    triangle: u32,
    first_cell: [u16; 3],
    lo: Vec3,
    hi: Vec3,
}

impl Grid {
    /// A crossing pair, testing only the triangles [`Grid::star_candidates`] leaves (all of them
    /// where the mesh is not star-shaped enough to leave fewer).
    fn find_crossing_where_possible(&mut self, mesh: &TriMesh) -> Option<(usize, usize)> {
        if !self.star_candidates(mesh) {
            self.ids.clear();
            self.ids.extend(0..mesh.triangles.len() as u32);
        }
        if self.ids.len() < 2 {
            return None;
        }
        self.find_crossing(mesh)
    }

    /// The triangles a crossing could involve, into `ids`, by the degree of the central
    /// projection; false where the test does not apply (then any pair may cross).
    ///
    /// Seen from a centre `c`, project the closed, consistently oriented mesh onto the unit
    /// sphere. Each triangle that faces away from `c` maps with positive orientation; the
    /// others (`facing_in`) with negative or none. The number of times the mesh winds around
    /// `c` is the signed count of the preimages of any direction (the solid angles' sum over
    /// 4 pi). Where it is 1, a direction that no facing-in triangle covers has preimages of
    /// positive sign only, hence exactly one: two triangles that cross there would give its
    /// neighbours two. So every crossing lies in a direction some facing-in triangle covers,
    /// and only the triangles whose projections meet theirs need testing, none at all on a
    /// star-shaped hull (12 of the 20 base shapes from their volume centroid). Projections are
    /// bounded by the boxes of their corners' unit directions, grown by the spherical bulge
    /// `1 - cos(largest corner angle)`, and met in a 32^3 grid over the directions: a
    /// superset, so the answer is the full test's.
    fn star_candidates(&mut self, mesh: &TriMesh) -> bool {
        let Some(centre) = mesh.volume_centroid() else { return false };
        self.directions.clear();
        for p in &mesh.positions {
            let d = [p[0] as f64 - centre[0], p[1] as f64 - centre[1], p[2] as f64 - centre[2]];
            let r = dot(d, d).sqrt();
            if !(r > 0.0 && r.is_finite()) {
                return false;
            }
            self.directions.push(d.map(|x| x / r));
        }
        // Facing in (the projection's orientation: the sign of the corners' directions' triple
        // product), and the winding number from the solid angles (Van Oosterom and Strackee's
        // formula for unit vectors).
        self.facing_in.clear();
        let mut solid = 0.0;
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let [a, b, c] = tri.map(|v| self.directions[v as usize]);
            let orientation = dot(a, cross(b, c));
            if orientation <= 1e-12 {
                self.facing_in.push(t as u32);
            }
            solid += 2.0 * small_atan2(orientation, 1.0 + dot(a, b) + dot(a, c) + dot(b, c));
        }
        let winding = solid / (4.0 * std::f64::consts::PI);
        if (winding - 1.0).abs().is_nan() || (winding - 1.0).abs() >= 0.25 {
            return false;
        }
        self.ids.clear();
        if self.facing_in.is_empty() {
            return true;
        }
        // Cells about the size of a triangle's direction box (a 1.1 m hull of 10k triangles
        // seen from its centroid: ~0.03); the facing-in triangles' cells as a sorted list.
        const DIMS: usize = 160;
        const REACH: f64 = 1.25;
        let cell_of = |x: f64| (((x + REACH) / (2.0 * REACH) * DIMS as f64).floor().max(0.0) as usize).min(DIMS - 1);
        let directions = &self.directions;
        let direction_box = |t: usize| -> ([usize; 3], [usize; 3]) {
            let [a, b, c] = mesh.triangles[t].map(|v| directions[v as usize]);
            let bulge = 1.0 - dot(a, b).min(dot(b, c)).min(dot(a, c));
            (
                std::array::from_fn(|k| cell_of(a[k].min(b[k]).min(c[k]) - bulge)),
                std::array::from_fn(|k| cell_of(a[k].max(b[k]).max(c[k]) + bulge)),
            )
        };
        let index = |i: usize, j: usize, k: usize| ((i * DIMS + j) * DIMS + k) as u32;
        self.marked.clear();
        for &t in &self.facing_in {
            let (lo, hi) = direction_box(t as usize);
            if (0..3).map(|k| hi[k] - lo[k] + 1).product::<usize>() > 4096 {
                return false; // a huge projection (a triangle near the centre): test everything
            }
            for i in lo[0]..=hi[0] {
                for j in lo[1]..=hi[1] {
                    for k in lo[2]..=hi[2] {
                        self.marked.push(index(i, j, k));
                    }
                }
            }
        }
        self.marked.sort_unstable();
        self.marked.dedup();
        let marked = &self.marked;
        for t in 0..mesh.triangles.len() {
            let (lo, hi) = direction_box(t);
            // A large projection (a triangle close to the centre) is kept rather than looked up
            // cell by cell.
            let large = (0..3).map(|k| hi[k] - lo[k] + 1).product::<usize>() > 64;
            let meets = large
                || (lo[0]..=hi[0]).any(|i| {
                    (lo[1]..=hi[1]).any(|j| (lo[2]..=hi[2]).any(|k| marked.binary_search(&index(i, j, k)).is_ok()))
                });
            if meets {
                self.ids.push(t as u32);
            }
        }
        true
    }

    /// The grid's cells per axis and the entries the boxes take, with `boxes` filled in.
    /// Cells are about twice an average edge; coarser where a few large triangles would
    /// otherwise cover so many cells that the entries outgrow the mesh (a hostile STL: one
    /// huge triangle among many small ones), and where the box holds far more cells than
    /// there are triangles (a few tiny triangles far apart: a 1024^3 grid of them took 4 GiB),
    /// so both the entries and the cells stay a small multiple of the triangles.
    /// `mean_area` is the whole mesh's mean triangle area, however few triangles `ids` holds.
    fn size_cells(&mut self, lo: Vec3, hi: Vec3, mean_area: f64) -> ([usize; 3], usize) {
        let nt = self.extents.len() as u64;
        let mut cell = 2.0 * (mean_area * 2.0).sqrt().max(1e-9);
        loop {
            let dims: [usize; 3] =
                std::array::from_fn(|k| (((hi[k] - lo[k]) as f64 / cell).ceil() as usize).clamp(1, 1024));
            let cell_of = |p: f32, k: usize| -> u16 {
                (((p as f64 - lo[k] as f64) / cell).floor().max(0.0) as usize).min(dims[k] - 1) as u16
            };
            self.boxes.clear();
            self.boxes.extend(self.extents.iter().map(|(mn, mx)| {
                (std::array::from_fn(|k| cell_of(mn[k], k)), std::array::from_fn(|k| cell_of(mx[k], k)))
            }));
            let covered: u64 =
                self.boxes.iter().map(|(a, b)| (0..3).map(|k| u64::from(b[k] - a[k] + 1)).product::<u64>()).sum();
            let cells = dims.iter().map(|&d| d as u64).product::<u64>();
            if (covered <= 16 * nt + 64 && cells <= MAX_CELLS_PER_TRIANGLE * nt + 4096) || dims == [1, 1, 1] {
                return (dims, covered as usize);
            }
            cell *= 2.0;
        }
    }

    /// A crossing pair among the triangles in `ids`.
    fn find_crossing(&mut self, mesh: &TriMesh) -> Option<(usize, usize)> {
        let (lo, hi) = mesh.bounds()?;
        self.extents.clear();
        self.extents.extend(self.ids.iter().map(|&t| {
            let c = mesh.corners(t as usize);
            (
                std::array::from_fn(|k| c[0][k].min(c[1][k]).min(c[2][k])),
                std::array::from_fn(|k| c[0][k].max(c[1][k]).max(c[2][k])),
            )
        }));
        let (dims, covered) = self.size_cells(lo, hi, mesh.area() / mesh.triangles.len() as f64);
        let key = |c: [u16; 3]| (c[0] as usize * dims[1] + c[1] as usize) * dims[2] + c[2] as usize;
        let cells = dims[0] * dims[1] * dims[2];
        // Counting sort: count per cell, turn the counts into starts, place (each start moves
        // to its cell's end).
        self.ends.clear();
        self.ends.resize(cells, 0);
        for (a, b) in &self.boxes {
            for i in a[0]..=b[0] {
                for j in a[1]..=b[1] {
                    for k in a[2]..=b[2] {
                        self.ends[key([i, j, k])] += 1;
                    }
                }
            }
        }
        let mut total = 0;
        for end in &mut self.ends {
            let count = *end;
            *end = total;
            total += count;
        }
        self.entries.clear();
        self.entries.resize(covered, Entry { triangle: 0, first_cell: [0; 3], lo: [0.0; 3], hi: [0.0; 3] });
        for (i, (a, b)) in self.boxes.iter().enumerate() {
            let (lo, hi) = self.extents[i];
            let entry = Entry { triangle: self.ids[i], first_cell: *a, lo, hi };
            for i in a[0]..=b[0] {
                for j in a[1]..=b[1] {
                    for k in a[2]..=b[2] {
                        let slot = &mut self.ends[key([i, j, k])];
                        self.entries[*slot as usize] = entry;
                        *slot += 1;
                    }
                }
            }
        }
        let scale = (0..3).map(|k| (hi[k] - lo[k]) as f64).fold(0.0, f64::max).max(1e-9);
        let mut begin = 0;
        for c in 0..cells {
            let end = self.ends[c] as usize;
            let list = &mut self.entries[begin..end];
            begin = end;
            // Sweep along x: once a box starts beyond s's end, so do all after it.
            list.sort_unstable_by(|a, b| a.lo[0].total_cmp(&b.lo[0]));
            for (i, es) in list.iter().enumerate() {
                let ts = mesh.triangles[es.triangle as usize];
                for et in &list[i + 1..] {
                    if et.lo[0] > es.hi[0] {
                        break;
                    }
                    if es.hi[1] < et.lo[1] || et.hi[1] < es.lo[1] || es.hi[2] < et.lo[2] || et.hi[2] < es.lo[2] {
                        continue; // boxes apart
                    }
                    // Test each pair once: in the lowest cell both boxes cover.
                    if key(std::array::from_fn(|k| es.first_cell[k].max(et.first_cell[k]))) != c {
                        continue;
                    }
                    let tt = mesh.triangles[et.triangle as usize];
                    if ts.iter().any(|v| tt.contains(v)) {
                        continue; // adjacent: they touch by construction
                    }
                    let (a, b) = (mesh.corners(es.triangle as usize), mesh.corners(et.triangle as usize));
                    if one_side(a, b, scale) || one_side(b, a, scale) || !triangles_cross(a, b) {
                        continue;
                    }
                    let (s, t) = (es.triangle as usize, et.triangle as usize);
                    return Some((s.min(t), s.max(t)));
                }
            }
        }
        None
    }
}

/// `atan2(y, x)`, by its series where the angle is small (a triangle's solid angle from a
/// hull's centre: the sum over 10k of them needs to be right to a fraction of pi, not to the
/// last bit, and `atan2` itself is most of the star test's time).
fn small_atan2(y: f64, x: f64) -> f64 {
    if x > 0.0 && y.abs() < 0.1 * x {
        let r = y / x;
        r * (1.0 - r * r * (1.0 / 3.0 - r * r / 5.0))
    } else {
        y.atan2(x)
    }
}

/// All three corners of `b` strictly on one side of `a`'s plane, by more than rounding (in a
/// mesh of extent `scale`): then the two cannot cross.
fn one_side(a: [Vec3; 3], b: [Vec3; 3], scale: f64) -> bool {
    let n = cross(sub(a[1], a[0]), sub(a[2], a[0]));
    let margin = 1e-12 * dot(n, n).sqrt() * scale;
    let d = b.map(|p| dot(n, sub(p, a[0])));
    d.iter().all(|&x| x > margin) || d.iter().all(|&x| x < -margin)
}

/// [`check`] for a mesh whose triangles are those of a valid hull moved vertex by vertex (a
/// deformed rest mesh): the topology cannot have changed, so only the geometry is checked.
pub fn check_moved(mesh: &TriMesh) -> Result<(), Invalid> {
    if let Some(i) = mesh.positions.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(Invalid::NonFinite(i));
    }
    let v = mesh.signed_volume();
    if v.is_nan() || v <= 0.0 {
        return Err(Invalid::NonPositiveVolume(v));
    }
    if let Some((a, b)) = find_self_intersection(mesh) {
        return Err(Invalid::SelfIntersecting(a, b));
    }
    Ok(())
}

/// True if an edge of either triangle passes through the other. Coplanar overlaps are not
/// detected; smooth hull meshes do not produce them.
fn triangles_cross(a: [Vec3; 3], b: [Vec3; 3]) -> bool {
    (0..3).any(|k| segment_hits_triangle(a[k], a[(k + 1) % 3], b))
        || (0..3).any(|k| segment_hits_triangle(b[k], b[(k + 1) % 3], a))
}

/// Moller-Trumbore, restricted to the segment p..q, with the triangle's interior only.
fn segment_hits_triangle(p: Vec3, q: Vec3, tri: [Vec3; 3]) -> bool {
    let d = sub(q, p);
    let e1 = sub(tri[1], tri[0]);
    let e2 = sub(tri[2], tri[0]);
    let h = cross(d, e2);
    let det = dot(e1, h);
    let scale = dot(d, d).sqrt() * dot(e1, e1).sqrt() * dot(e2, e2).sqrt();
    if det.abs() <= 1e-12 * scale {
        return false;
    }
    let inv = 1.0 / det;
    let s = sub(p, tri[0]);
    let u = inv * dot(s, h);
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let qv = cross(s, e1);
    let v = inv * dot(d, qv);
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    let t = inv * dot(e2, qv);
    (0.0..=1.0).contains(&t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::unit_cube as cube;

    /// The full broad phase over every triangle, for comparison.
    fn full_test(mesh: &TriMesh) -> Option<(usize, usize)> {
        let mut grid = Grid::default();
        grid.ids.extend(0..mesh.triangles.len() as u32);
        grid.find_crossing(mesh)
    }

    #[test]
    fn the_star_test_finds_what_the_full_test_finds() {
        use crate::{Ellipsoid, Library, ShapeSpace, PARAMS};
        let space = ShapeSpace::new(Ellipsoid { resolution: 4, ..Ellipsoid::default() });
        let library = Library::shipped().unwrap();
        // Base shapes, blends of pairs, and random pushes of growing size, from harmless to
        // folding: both tests must agree on every one, and both outcomes must occur.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut valid, mut folded) = (0, 0);
        for (i, a) in library.shapes.iter().enumerate() {
            let b = &library.shapes[(i * 7 + 3) % library.shapes.len()];
            for push in [0.0, 0.02, 0.05, 0.1, 0.2] {
                let params: Vec<f64> = (0..PARAMS)
                    .map(|k| {
                        let w = uniform();
                        w * a.params[k] + (1.0 - w) * b.params[k] + push * (2.0 * uniform() - 1.0)
                    })
                    .collect();
                let mesh = space.deform_unchecked(&params);
                let (fast, full) = (find_self_intersection(&mesh), full_test(&mesh));
                assert_eq!(fast.is_some(), full.is_some(), "{} / {} push {push}: {fast:?} {full:?}", a.name, b.name);
                if full.is_some() {
                    folded += 1;
                } else {
                    valid += 1;
                }
            }
        }
        assert!(valid > 10 && folded > 10, "{valid} valid, {folded} folded");
    }

    #[test]
    fn a_few_tiny_triangles_far_apart_get_a_small_grid() {
        // Found by the STL fuzzer: 64 specks along a 1 km diagonal once asked for 1024^3 cells.
        let mut mesh = TriMesh::default();
        for i in 0..64u32 {
            let p = i as f32 * 16.0;
            mesh.positions.extend([[p, p, p], [p + 1e-4, p, p], [p, p + 1e-4, p]]);
            mesh.triangles.push([3 * i, 3 * i + 1, 3 * i + 2]);
        }
        let mut grid = Grid::default();
        grid.ids.extend(0..64);
        assert_eq!(grid.find_crossing(&mesh), None);
        let cells = grid.ends.len() as u64;
        assert!(cells <= 64 * 64 + 4096, "{cells} cells for 64 triangles");
    }

    #[test]
    fn cube_is_valid() {
        assert_eq!(check(&cube()), Ok(()));
    }

    #[test]
    fn hole_is_reported() {
        let mut m = cube();
        m.triangles.pop();
        assert!(matches!(check(&m), Err(Invalid::Open(3, _, _))), "{:?}", check(&m));
    }

    #[test]
    fn inside_out_is_reported() {
        let mut m = cube();
        for t in &mut m.triangles {
            t.swap(1, 2);
        }
        assert!(matches!(check(&m), Err(Invalid::NonPositiveVolume(_))));
    }

    #[test]
    fn flipped_triangle_is_reported() {
        let mut m = cube();
        m.triangles[0].swap(1, 2);
        assert!(matches!(check(&m), Err(Invalid::Inconsistent(_, _))));
    }

    #[test]
    fn two_cubes_sharing_a_vertex_are_not_manifold() {
        let a = cube();
        let mut m = a.clone();
        let off = m.positions.len() as u32;
        // Second cube translated by (1,1,1): its vertex 0 coincides with the first cube's vertex 7.
        for p in &a.positions {
            m.positions.push([p[0] + 1.0, p[1] + 1.0, p[2] + 1.0]);
        }
        for t in &a.triangles {
            m.triangles.push(t.map(|v| if v == 0 { 7 } else { v + off }));
        }
        assert!(matches!(check(&m), Err(Invalid::NonManifoldVertex(7, 2))), "{:?}", check(&m));
    }

    #[test]
    fn overlapping_cubes_intersect() {
        let a = cube();
        let mut m = a.clone();
        let off = m.positions.len() as u32;
        for p in &a.positions {
            m.positions.push([p[0] + 0.5, p[1] + 0.3, p[2] + 0.2]);
        }
        for t in &a.triangles {
            m.triangles.push(t.map(|v| v + off));
        }
        assert!(matches!(check(&m), Err(Invalid::SelfIntersecting(_, _))));
    }
}
