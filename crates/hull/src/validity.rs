//! Is a mesh a hull that can be simulated and printed?
//!
//! Closed, edge-manifold, vertex-manifold, consistently and outwardly oriented, free of
//! self-intersections, with positive volume. The self-intersection test is ours (a uniform grid
//! broad phase and edge-through-triangle tests, about a hundred lines) rather than a geometry
//! crate, so that the check runs in the browser without pulling a physics engine into the wasm.

use std::collections::HashMap;

use crate::mesh::{cross, dot, sub, TriMesh, Vec3};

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
/// Broad phase: a uniform grid of cells about twice an average edge, as a sorted list of
/// (cell, triangle) entries rather than a hash map of lists (one allocation, cache-friendly).
/// A pair that shares several cells is tested only in the lowest cell of the overlap of
/// their boxes, so no set of tested pairs is needed.
pub fn find_self_intersection(mesh: &TriMesh) -> Option<(usize, usize)> {
    let (lo, hi) = mesh.bounds()?;
    let nt = mesh.triangles.len();
    let avg_edge = (mesh.area() / nt as f64 * 2.0).sqrt().max(1e-9);
    let cell = 2.0 * avg_edge;
    let dims: [usize; 3] = std::array::from_fn(|k| (((hi[k] - lo[k]) as f64 / cell).ceil() as usize).clamp(1, 1024));
    let cell_of =
        |p: f32, k: usize| -> usize { (((p as f64 - lo[k] as f64) / cell).floor().max(0.0) as usize).min(dims[k] - 1) };
    // Per triangle: its box in space and in cells.
    let extents: Vec<(Vec3, Vec3)> = (0..nt)
        .map(|t| {
            let c = mesh.corners(t);
            (
                std::array::from_fn(|k| c[0][k].min(c[1][k]).min(c[2][k])),
                std::array::from_fn(|k| c[0][k].max(c[1][k]).max(c[2][k])),
            )
        })
        .collect();
    let boxes: Vec<([usize; 3], [usize; 3])> = extents
        .iter()
        .map(|(mn, mx)| (std::array::from_fn(|k| cell_of(mn[k], k)), std::array::from_fn(|k| cell_of(mx[k], k))))
        .collect();
    let key = |i: usize, j: usize, k: usize| ((i * dims[1] + j) * dims[2] + k) as u64;
    let mut entries: Vec<(u64, u32)> = Vec::with_capacity(4 * nt);
    for (t, (a, b)) in boxes.iter().enumerate() {
        for i in a[0]..=b[0] {
            for j in a[1]..=b[1] {
                for k in a[2]..=b[2] {
                    entries.push((key(i, j, k), t as u32));
                }
            }
        }
    }
    entries.sort_unstable();
    let mut start = 0;
    while start < entries.len() {
        let c = entries[start].0;
        let end = start + entries[start..].iter().take_while(|e| e.0 == c).count();
        let list = &entries[start..end];
        for (i, &(_, s)) in list.iter().enumerate() {
            for &(_, t) in &list[i + 1..] {
                let (s, t) = (s as usize, t as usize);
                let (bs, bt) = (boxes[s], boxes[t]);
                // Test each pair once: in the lowest cell both boxes cover.
                if key(bs.0[0].max(bt.0[0]), bs.0[1].max(bt.0[1]), bs.0[2].max(bt.0[2])) != c {
                    continue;
                }
                let ((mns, mxs), (mnt, mxt)) = (extents[s], extents[t]);
                if (0..3).any(|k| mxs[k] < mnt[k] || mxt[k] < mns[k]) {
                    continue; // boxes apart
                }
                let (ts, tt) = (mesh.triangles[s], mesh.triangles[t]);
                if ts.iter().any(|v| tt.contains(v)) {
                    continue; // adjacent: they touch by construction
                }
                if triangles_cross(mesh.corners(s), mesh.corners(t)) {
                    return Some((s.min(t), s.max(t)));
                }
            }
        }
        start = end;
    }
    None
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
