//! The parts of every base shape that can hold the tube, and of the shipped optima, checked as
//! a printer and a builder would: closed manifold parts that fit the bed, a wall at least as
//! thick as asked, the parts' union the shell, the tube's room free of every part, and no void
//! water cannot reach, no self-intersection, and every STL as written the part it stands for.

use glidewright_fab::{fabricate, FabError, Kit, OptionName, Options, PartMesh, TubeSpec};
use glidewright_hull::{Library, ShapeSpace, TriMesh};

fn hull(params: &[f64]) -> TriMesh {
    ShapeSpace::default().deform(params).expect("a valid hull")
}

/// A mesh's surface for distance queries (parry's BVH, the library the crate's own distance
/// field uses), built once per mesh.
struct Surface(parry3d_f64::shape::TriMesh);

impl Surface {
    fn of(mesh: &PartMesh) -> Surface {
        let vertices = mesh.positions.iter().map(|v| parry3d_f64::math::Vector::new(v[0], v[1], v[2])).collect();
        Surface(parry3d_f64::shape::TriMesh::new(vertices, mesh.triangles.clone()).expect("a triangle mesh"))
    }

    /// The distance from `p` to the nearest point of the surface.
    fn distance(&self, p: [f64; 3]) -> f64 {
        use parry3d_f64::query::PointQuery;
        let q = parry3d_f64::math::Vector::new(p[0], p[1], p[2]);
        (self.0.project_local_point(q, false).point - q).length()
    }
}

/// Edges of `mesh` that pass through a triangle they do not belong to, their ends on opposite
/// sides of its plane (Moller-Trumbore on the candidates a uniform grid of the triangles' boxes
/// gives): 0 for a mesh without self-intersection. Triangles sharing a vertex with the edge are skipped, so touching
/// neighbours do not count, and so are degenerate ones (under 1e-6 mm^2).
fn self_intersections(mesh: &PartMesh) -> usize {
    use std::collections::HashMap;
    let p = &mesh.positions;
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let cross =
        |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cell = 8.0;
    let key = |q: [f64; 3]| q.map(|c| (c / cell).floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let c = tri.map(|i| p[i as usize]);
        let lo = key([0, 1, 2].map(|k| c.iter().map(|v| v[k]).fold(f64::MAX, f64::min)));
        let hi = key([0, 1, 2].map(|k| c.iter().map(|v| v[k]).fold(f64::MIN, f64::max)));
        for i in lo[0]..=hi[0] {
            for j in lo[1]..=hi[1] {
                for k in lo[2]..=hi[2] {
                    grid.entry([i, j, k]).or_default().push(t);
                }
            }
        }
    }
    let mut hits = 0;
    for tri in &mesh.triangles {
        for e in 0..3 {
            let (a, b) = (tri[e], tri[(e + 1) % 3]);
            if a > b {
                continue; // each edge once
            }
            let (o, d) = (p[a as usize], sub(p[b as usize], p[a as usize]));
            let (lo, hi) =
                (key([0, 1, 2].map(|k| o[k].min(o[k] + d[k]))), key([0, 1, 2].map(|k| o[k].max(o[k] + d[k]))));
            let mut seen = std::collections::HashSet::new();
            for i in lo[0]..=hi[0] {
                for j in lo[1]..=hi[1] {
                    for k in lo[2]..=hi[2] {
                        for &t in grid.get(&[i, j, k]).map(Vec::as_slice).unwrap_or(&[]) {
                            let other = mesh.triangles[t];
                            if other.contains(&a) || other.contains(&b) || !seen.insert(t) {
                                continue;
                            }
                            let [v0, v1, v2] = other.map(|i| p[i as usize]);
                            let (e1, e2) = (sub(v1, v0), sub(v2, v0));
                            let h = cross(d, e2);
                            let det = dot(e1, h);
                            let area = 0.5 * dot(cross(e1, e2), cross(e1, e2)).sqrt();
                            if det.abs() < 1e-12 || area < 1e-6 {
                                continue;
                            }
                            // The edge passes through the triangle only if its ends lie on
                            // opposite sides of the triangle's plane: an edge in the plane
                            // (its ends 1e-13 mm off it, where a cut meets a bulkhead's face)
                            // touches, and its crossing point is round-off.
                            let normal = cross(e1, e2);
                            let side = |q: [f64; 3]| dot(sub(q, v0), normal) / (2.0 * area);
                            let (sa, sb) = (side(o), side(p[b as usize]));
                            if sa * sb >= 0.0 || sa.abs() < 1e-9 || sb.abs() < 1e-9 {
                                continue;
                            }
                            let s = sub(o, v0);
                            let u = dot(s, h) / det;
                            let q = cross(s, e1);
                            let v = dot(d, q) / det;
                            let t = dot(e2, q) / det;
                            // Crossings within round-off of an edge's end or a triangle's
                            // border are the touching of neighbours in floating point, not
                            // self-intersection (a 1e-8 mm^2 sliver met at its corner, say).
                            let inside = 1e-6;
                            if u > inside && v > inside && u + v < 1.0 - inside && t > inside && t < 1.0 - inside {
                                hits += 1;
                            }
                        }
                    }
                }
            }
        }
    }
    hits
}

/// Everything the issue asks of a kit.
fn check_kit(name: &str, kit: &Kit, hull: &TriMesh) {
    let o = kit.options;
    assert!(!kit.parts.is_empty(), "{name}: no parts");
    // No part intersects itself: no edge passes through another of its triangles.
    let crossing: Vec<(String, usize)> =
        kit.parts.iter().map(|p| (p.name.clone(), self_intersections(&p.assembled))).filter(|(_, n)| *n > 0).collect();
    assert!(crossing.is_empty(), "{name}: parts with edges through other triangles: {crossing:?}");
    for part in &kit.parts {
        assert!(part.checks.closed_manifold && part.assembled.is_closed_manifold(), "{name}/{}: not closed", part.name);
        let printed = part.printed();
        let [lo, hi] = printed.bounds();
        for k in 0..3 {
            assert!(lo[k] > -1e-6 && hi[k] <= o.bed[k] + 1e-6, "{name}/{}: off the bed {lo:?}..{hi:?}", part.name);
        }
        assert!(part.checks.fits_bed);
        let (turned, before) = (printed.volume(), part.assembled.volume());
        assert!(
            (turned - before).abs() < 1e-3 + 1e-6 * before.abs(),
            "{name}/{}: turning changed it ({before} -> {turned})",
            part.name
        );
        assert!(part.volume > 0.0, "{name}/{}: inside out", part.name);
    }
    // The files as written: every STL, read back (corners welded by their f32 position, as any
    // reader does), is the part's closed manifold, no triangle collapsed by the round-off, unless
    // the part's own surface touches itself (its checks say so; counted and printed).
    let files = kit.files();
    let mut touching = Vec::new();
    for part in &kit.parts {
        let (_, bytes) = files.iter().find(|(f, _)| *f == format!("{}.stl", part.name)).expect("no STL of a part");
        let read = glidewright_hull::formats::parse_stl(bytes, glidewright_hull::formats::Units::Millimetres).unwrap();
        let same = read.triangles.len() == part.assembled.triangles.len()
            && PartMesh { positions: vec![[0.0; 3]; read.positions.len()], triangles: read.triangles }
                .is_closed_manifold();
        assert_eq!(same, part.checks.stl_manifold, "{name}/{}: its checks misreport its STL", part.name);
        if !same {
            touching.push(part.name.clone());
        }
    }
    eprintln!("{name}: parts whose STL is not a closed manifold (the surface touches itself): {touching:?}");
    assert!(files.iter().any(|(f, _)| f == "parts.json") && files.iter().any(|(f, _)| f == "README.txt"));
    // parts.3mf, read back: every part by name, its triangles as in its STL, its corners within
    // the file's 1e-4 mm of the part on the bed, each part laid beside the last.
    let (_, bytes) = files.iter().find(|(f, _)| f == "parts.3mf").expect("no parts.3mf");
    let models = threemf::read(std::io::Cursor::new(bytes)).expect("parts.3mf does not read back");
    assert_eq!(models.len(), 1, "{name}: parts.3mf holds {} models", models.len());
    let model = &models[0];
    assert_eq!(model.resources.object.len(), kit.parts.len(), "{name}: parts.3mf's objects");
    let mut right_of = f64::MIN;
    for ((object, item), part) in model.resources.object.iter().zip(&model.build.item).zip(&kit.parts) {
        assert_eq!(object.name.as_deref(), Some(part.name.as_str()));
        assert_eq!(item.objectid, object.id);
        let mesh = object.mesh.as_ref().expect("an object without a mesh");
        let printed = part.printed();
        assert_eq!(mesh.triangles.triangle.len(), printed.triangles.len(), "{name}/{}: 3MF triangles", part.name);
        for (t, want) in mesh.triangles.triangle.iter().zip(&printed.triangles) {
            assert_eq!([t.v1 as u32, t.v2 as u32, t.v3 as u32], *want);
        }
        for (v, want) in mesh.vertices.vertex.iter().zip(&printed.positions) {
            let off = (v.x - want[0]).abs().max((v.y - want[1]).abs()).max((v.z - want[2]).abs());
            assert!(off <= 0.6e-4, "{name}/{}: a 3MF vertex {off} mm off", part.name);
        }
        let shift = item.transform.expect("a build item without its place")[9];
        assert!(shift > right_of, "{name}/{}: overlaps the part before it in parts.3mf", part.name);
        right_of = shift + printed.bounds()[1][0];
    }
    // The parts' union is the assembled shell: cuts lose nothing and add nothing but the
    // slivers they report, and those are specks.
    let sum: f64 = kit.parts.iter().map(|p| p.volume).sum();
    let area = hull.area() * 1e6;
    assert!(
        (sum + kit.slivers.1 - kit.assembled_volume).abs() < 0.1 * area * 1e-3,
        "{name}: parts {sum} and slivers {:?} against assembled {}",
        kit.slivers,
        kit.assembled_volume
    );
    assert!(kit.slivers.1.abs() < 1e-4 * kit.assembled_volume, "{name}: slivers {:?} left out", kit.slivers);
    assert!(kit.assembled_volume > kit.shell_volume * 0.5, "{name}: the holes took half the shell");
    assert!(!kit.saddles.is_empty() && !kit.bosses.is_empty(), "{name}: no saddles or no bosses");
    assert!(!kit.flood_holes.is_empty() && !kit.vent_holes.is_empty(), "{name}: the shell cannot flood");
    assert_eq!(kit.sealed_voids, 0, "{name}: a part holds a closed void (sealed air)");

    // The wall: a point half a wall in from the hull's surface (at vertices away from holes,
    // bulkheads and cuts) has no part surface nearer than half a wall, so the inner surface is
    // at least the wall from the outer one there.
    let normals = hull.vertex_normals();
    let outer = Surface::of(&PartMesh {
        positions: hull.positions.iter().map(|p| p.map(|c| c as f64 * 1000.0)).collect(),
        triangles: hull.triangles.clone(),
    });
    let surfaces: Vec<(Surface, [[f64; 3]; 2])> =
        kit.parts.iter().map(|part| (Surface::of(&part.assembled), part.assembled.bounds())).collect();
    let mut checked = 0;
    for (p, n) in hull.positions.iter().zip(&normals).step_by(53) {
        let p = p.map(|c| c as f64 * 1000.0);
        let holes = kit.flood_holes.iter().chain(&kit.vent_holes).chain(&kit.bosses);
        if holes.into_iter().any(|h| (h[0] - p[0]).hypot(h[1] - p[1]) < 12.0)
            || kit.saddles.iter().any(|s| (s - p[0]).abs() < 8.0)
            || kit.cells.planes(kit.seam_z).iter().any(|&(axis, c)| (p[axis] - c).abs() < 8.0)
            || (p[2] - kit.seam_z).abs() < 2.0
        {
            continue;
        }
        let h = 0.5 * o.wall;
        let q = [0, 1, 2].map(|k| p[k] - n[k] as f64 * h);
        if outer.distance(q) < h - 0.06 {
            // The hull itself is thinner than the wall here (a fin, a flipper): printed solid.
            continue;
        }
        let near: f64 = surfaces
            .iter()
            .filter(|(_, [lo, hi])| (0..3).all(|k| q[k] >= lo[k] - o.wall && q[k] <= hi[k] + o.wall))
            .map(|(surface, _)| surface.distance(q))
            .fold(f64::MAX, f64::min);
        assert!(
            near >= h - 0.06,
            "{name}: the wall at {p:?} is thinner than {} mm (a surface {near:.3} mm from its middle)",
            o.wall
        );
        checked += 1;
    }
    assert!(checked >= 20, "{name}: only {checked} wall samples");
    let tube_r = 0.5 * o.tube.diameter + o.tube.clearance;
    let [[x0, yc, zc], [x1, ..]] = kit.tube_axis;
    // The tube's room: no part reaches into it (sampled on the tube's surface, a hair inside the
    // clearance).
    for part in &kit.parts {
        let [lo, hi] = part.assembled.bounds();
        if hi[0] < x0 || lo[0] > x1 {
            continue;
        }
        for p in &part.assembled.positions {
            let r = (p[1] - yc).hypot(p[2] - zc);
            if p[0] > x0 - o.tube.clearance + 0.01 && p[0] < x1 + o.tube.clearance - 0.01 {
                assert!(
                    r >= tube_r - 0.05,
                    "{name}/{}: a vertex at r {r:.2} inside the tube's room {tube_r}",
                    part.name
                );
            }
        }
    }
}

/// The shipped optima's design vectors, by angle.
fn optima() -> Vec<(String, Vec<f64>)> {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/optima.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["optima"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| {
            let params = o["params"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            (format!("optimum-{}", o["aoa_deg"]), params)
        })
        .collect()
}

#[test]
fn every_base_shape_that_holds_the_tube_and_every_optimum_becomes_parts_that_close_fit_and_keep_the_wall() {
    let lib = Library::shipped().unwrap();
    let mut made = Vec::new();
    let only = std::env::var("FAB_ONLY").ok();
    let designs = lib
        .shapes
        .iter()
        .map(|s| (s.name.clone(), s.params.clone()))
        .chain(optima())
        .filter(|(name, _)| only.as_ref().is_none_or(|o| name.starts_with(o.as_str())));
    for (name, params) in designs {
        let hull = hull(&params);
        let t = std::time::Instant::now();
        // The optimiser keeps 3 mm between the tube and the hull's vertices; between vertices
        // the surface comes up to 0.2 mm nearer (the 0-degree optimum), so the optima are built
        // at 0.3 mm clearance inside the 2.5 mm wall.
        let options = match name.starts_with("optimum") {
            true => Options { tube: TubeSpec { clearance: 0.3, ..TubeSpec::default() }, ..Options::default() },
            false => Options::default(),
        };
        match fabricate(&hull, &options) {
            Ok(kit) => {
                eprintln!(
                    "{name}: {} parts in {:.1} s, cuts {:?}, {} saddles, {} bosses, holes {} / {}, {} dowels, pockets {:?}, sealed voids {}, slivers {:?}",
                    kit.parts.len(),
                    t.elapsed().as_secs_f64(),
                    kit.cells.cuts.iter().map(Vec::len).collect::<Vec<_>>(),
                    kit.saddles.len(),
                    kit.bosses.len(),
                    kit.flood_holes.len(),
                    kit.vent_holes.len(),
                    kit.dowels,
                    kit.solid_pockets,
                    kit.sealed_voids,
                    kit.slivers
                );
                check_kit(&name, &kit, &hull);
                made.push(name);
            }
            Err(FabError::TubeDoesNotFit { by, .. }) => {
                assert!(
                    !name.starts_with("optimum"),
                    "{name}: the optimiser keeps the tube inside, yet it cuts {by} mm"
                );
                eprintln!("{name}: cannot hold the tube (by {by:.1} mm)");
            }
            Err(e) => panic!("{name}: {e}"),
        }
    }
    assert!(only.is_some() || made.len() >= 6, "only {made:?}");
}

#[test]
fn a_wall_too_thick_a_tube_too_big_and_a_bed_too_small_are_refused_with_the_figures() {
    let lib = Library::shipped().unwrap();
    let torpedo = hull(&lib.get("myring_torpedo").unwrap().params);
    // A tenth of the size: 108 mm long, 16 mm across.
    let model = torpedo.map_positions(|p| p.map(|c| c * 0.1));
    let thick = fabricate(&model, &Options { wall: 10.0, ..Options::default() });
    match thick {
        Err(FabError::WallTooThick { thickest, max_wall, .. }) => {
            assert!(thickest > 10.0 && thickest < 20.0 && max_wall < 10.0, "{thickest} {max_wall}")
        }
        other => panic!("a 10 mm wall in a 16 mm hull: {other:?}"),
    }
    let big = fabricate(
        &torpedo,
        &Options { tube: TubeSpec { diameter: 300.0, ..Default::default() }, ..Options::default() },
    );
    match big {
        Err(FabError::TubeDoesNotFit { by, .. }) => assert!(by > 50.0, "{by}"),
        other => panic!("a 300 mm tube in a 160 mm hull: {other:?}"),
    }
    let small = fabricate(&torpedo, &Options { bed: [30.0, 256.0, 256.0], ..Options::default() });
    assert!(matches!(&small, Err(FabError::BedTooSmall(m)) if m.contains("30 x 256 x 256")), "{small:?}");
    let nan = fabricate(&torpedo, &Options { wall: f64::NAN, ..Options::default() });
    assert!(matches!(&nan, Err(FabError::Option { option: OptionName::Wall, .. })), "{nan:?}");
    assert_eq!(nan.unwrap_err().to_string(), "the wall must be a number in 0.8..=20 mm, not NaN");
}

#[test]
fn the_self_intersection_check_finds_a_crossing() {
    // A flat triangle and an upright one through its middle; they share no vertex.
    let crossing = PartMesh {
        positions: vec![
            [0.0, 0.0, 0.0],
            [10.0, 0.0, 0.0],
            [0.0, 10.0, 0.0],
            [2.0, 2.0, -5.0],
            [3.0, 3.0, 5.0],
            [2.5, 2.0, 5.0],
        ],
        triangles: vec![[0, 1, 2], [3, 4, 5]],
    };
    assert!(self_intersections(&crossing) > 0);
    let apart = PartMesh {
        positions: crossing
            .positions
            .iter()
            .map(|p| [p[0], p[1], p[2] + if p[2] != 0.0 { 20.0 } else { 0.0 }])
            .collect(),
        ..crossing
    };
    assert_eq!(self_intersections(&apart), 0);
}
