//! The shell's two operations in each geometry kernel, on the same inputs: the hull minus its
//! inner offset (glidewright-fab's), then the top half (the shell and a box above the seam).
//! For every base shape and shipped optimum it times each and checks the result: closed and
//! manifold (every edge shared by two opposite triangles) and the volume the inputs imply.
//! Prints a markdown table (scripts/compare-mesh-libraries writes it to docs/data).

use std::time::Instant;

use glidewright_fab::{hull_and_cavity, Options, PartMesh};
use glidewright_hull::{Library, ShapeSpace};

/// A kernel's result as triangles, for the checks.
struct Soup {
    positions: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
}

impl Soup {
    fn mesh(&self) -> PartMesh {
        PartMesh { positions: self.positions.clone(), triangles: self.triangles.clone() }
    }
}

/// What a kernel did on one design.
struct Outcome {
    shell_ms: f64,
    half_ms: f64,
    shell: Result<f64, String>,
    half: Result<f64, String>,
}

/// A box above `z` over the box `lo..hi` (widened).
fn upper_box(lo: [f64; 3], hi: [f64; 3], z: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let m = PartMesh::cuboid([lo[0] - 10.0, lo[1] - 10.0, z], [hi[0] + 10.0, hi[1] + 10.0, hi[2] + 10.0]);
    (m.positions, m.triangles)
}

fn check(soup: Result<Soup, String>, expected: f64) -> Result<f64, String> {
    let mesh = soup?.mesh();
    if !mesh.is_closed_manifold() {
        return Err("not a closed manifold".into());
    }
    let v = mesh.volume();
    let off = (v - expected).abs() / expected.abs().max(1.0);
    if off > 1e-4 {
        return Err(format!("volume {:.1} cm^3 against {:.1}", v / 1000.0, expected / 1000.0));
    }
    Ok(v)
}

fn with_manifold_rust(
    hull: &PartMesh,
    cavity: &PartMesh,
    top: &(Vec<[f64; 3]>, Vec<[u32; 3]>),
) -> [(f64, Result<Soup, String>); 2] {
    use manifold_rust::manifold::Manifold;
    use manifold_rust::types::MeshGL64;
    let make = |p: &[[f64; 3]], t: &[[u32; 3]]| {
        Manifold::from_mesh_gl64(&MeshGL64 {
            num_prop: 3,
            vert_properties: p.iter().flatten().copied().collect(),
            tri_verts: t.iter().flatten().map(|&i| i as u64).collect(),
            ..Default::default()
        })
    };
    let out = |m: &Manifold| {
        let gl = m.get_mesh_gl64(-1);
        Ok(Soup {
            positions: gl.vert_properties.chunks_exact(gl.num_prop as usize).map(|c| [c[0], c[1], c[2]]).collect(),
            triangles: gl.tri_verts.chunks_exact(3).map(|t| [t[0] as u32, t[1] as u32, t[2] as u32]).collect(),
        })
    };
    let (h, c, b) =
        (make(&hull.positions, &hull.triangles), make(&cavity.positions, &cavity.triangles), make(&top.0, &top.1));
    let t = Instant::now();
    let shell = h.difference(&c);
    let shell_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let half = shell.intersection(&b);
    let half_ms = t.elapsed().as_secs_f64() * 1e3;
    [(shell_ms, out(&shell)), (half_ms, out(&half))]
}

fn with_boolmesh(
    hull: &PartMesh,
    cavity: &PartMesh,
    top: &(Vec<[f64; 3]>, Vec<[u32; 3]>),
) -> [(f64, Result<Soup, String>); 2] {
    use boolmesh::prelude::{compute_boolean, Manifold, OpType};
    let make = |p: &[[f64; 3]], t: &[[u32; 3]]| {
        let pos: Vec<f64> = p.iter().flatten().copied().collect();
        let idx: Vec<usize> = t.iter().flatten().map(|&i| i as usize).collect();
        Manifold::<f64>::new(&pos, &idx)
    };
    let out = |m: &Manifold<f64>| Soup {
        positions: m.ps.iter().map(|p| [p.x, p.y, p.z]).collect(),
        triangles: (0..m.nf).map(|f| [0, 1, 2].map(|k| m.hs[3 * f + k].tail as u32)).collect(),
    };
    let (h, c, b) = match (
        make(&hull.positions, &hull.triangles),
        make(&cavity.positions, &cavity.triangles),
        make(&top.0, &top.1),
    ) {
        (Ok(h), Ok(c), Ok(b)) => (h, c, b),
        (h, c, b) => {
            let why = [h.err(), c.err(), b.err()].into_iter().flatten().next().unwrap_or_default();
            return [(0.0, Err(format!("input refused: {why}"))), (0.0, Err("input refused".into()))];
        }
    };
    let t = Instant::now();
    let shell = compute_boolean(&h, &c, OpType::Subtract);
    let shell_ms = t.elapsed().as_secs_f64() * 1e3;
    let Ok(shell) = shell else {
        return [
            (shell_ms, Err(format!("failed: {}", shell.err().unwrap_or_default()))),
            (0.0, Err("no shell".into())),
        ];
    };
    let t = Instant::now();
    let half = compute_boolean(&shell, &b, OpType::Intersect);
    let half_ms = t.elapsed().as_secs_f64() * 1e3;
    [(shell_ms, Ok(out(&shell))), (half_ms, half.map(|m| out(&m)))]
}

fn main() {
    let lib = Library::shipped().expect("the shipped base shapes");
    let optima: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../models/optima.json"))
            .expect("models/optima.json"),
    )
    .expect("optima JSON");
    let mut designs: Vec<(String, Vec<f64>)> = lib.shapes.iter().map(|s| (s.name.clone(), s.params.clone())).collect();
    for o in optima["optima"].as_array().expect("optima") {
        let params = o["params"].as_array().expect("params").iter().map(|x| x.as_f64().expect("number")).collect();
        designs.push((format!("optimum {} deg", o["aoa_deg"]), params));
    }
    type Kernel = fn(&PartMesh, &PartMesh, &(Vec<[f64; 3]>, Vec<[u32; 3]>)) -> [(f64, Result<Soup, String>); 2];
    let kernels: [(&str, Kernel); 2] =
        [("manifold-rust 0.19.6", with_manifold_rust), ("boolmesh 0.2.2", with_boolmesh)];
    println!(
        "| design | hull / cavity triangles | {} |",
        kernels.map(|k| format!("{}: shell, half (ms)", k.0)).join(" | ")
    );
    println!("|---|---|{}", "---|".repeat(kernels.len()));
    let mut totals = vec![(0.0, 0.0, 0usize); kernels.len()];
    for (name, params) in &designs {
        let hull = ShapeSpace::default().deform(params).expect("a valid hull");
        let (solid, cavity) = hull_and_cavity(&hull, &Options::default()).expect("an inner offset");
        let [lo, hi] = solid.bounds();
        let top = upper_box(lo, hi, 0.5 * (lo[2] + hi[2]));
        let shell_volume = solid.volume() - cavity.volume();
        let mut cells = Vec::new();
        let mut reference_half: Option<f64> = None;
        for (k, (_, run)) in kernels.iter().enumerate() {
            let [(shell_ms, shell), (half_ms, half)] = run(&solid, &cavity, &top);
            let shell = check(shell, shell_volume);
            // The half's volume is held against the first kernel's.
            let half = match &half {
                Ok(s) => {
                    let v = s.mesh().volume();
                    check(half, *reference_half.get_or_insert(v))
                }
                Err(e) => Err(e.clone()),
            };
            let o = Outcome { shell_ms, half_ms, shell, half };
            let ok = o.shell.is_ok() && o.half.is_ok();
            if ok {
                totals[k].0 += o.shell_ms;
                totals[k].1 += o.half_ms;
                totals[k].2 += 1;
            }
            cells.push(match (&o.shell, &o.half) {
                (Ok(_), Ok(_)) => format!("{:.0}, {:.0}", o.shell_ms, o.half_ms),
                (Err(e), _) => format!("**shell {e}**"),
                (_, Err(e)) => format!("{:.0}, **half {e}**", o.shell_ms),
            });
        }
        println!("| {name} | {} / {} | {} |", solid.triangles.len(), cavity.triangles.len(), cells.join(" | "));
    }
    println!(
        "| **all {} designs** | | {} |",
        designs.len(),
        totals
            .iter()
            .map(|(s, h, n)| format!("{n} right; {:.1} s, {:.1} s over those", s / 1e3, h / 1e3))
            .collect::<Vec<_>>()
            .join(" | ")
    );
}
