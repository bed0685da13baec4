//! STL (binary and ASCII) and OBJ, to and from bytes. No file system here: callers own the IO.
//!
//! Written here, not taken from `stl_io`: we need a distinct, user-readable error for each way an
//! STL goes wrong (truncated, unparseable, NaN, empty, absurd size, open, non-manifold) and
//! welding that the validity check can rely on; the formats themselves are a page of code.

use std::collections::HashMap;
use std::fmt::Write as _;

use crate::mesh::{cross, sub, TriMesh, Vec3};
use crate::validity::{self, Invalid};

/// Units of coordinates in a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Units {
    /// Metres (every computation, and the CFD cases' own files).
    Metres,
    /// Millimetres (files for people: what slicers and CAD expect).
    Millimetres,
}

impl Units {
    /// Metres per file unit.
    pub fn scale(self) -> f32 {
        match self {
            Units::Metres => 1.0,
            Units::Millimetres => 0.001,
        }
    }

    /// Parses `m` or `mm`.
    pub fn parse(s: &str) -> Option<Units> {
        match s {
            "m" => Some(Units::Metres),
            "mm" => Some(Units::Millimetres),
            _ => None,
        }
    }

    /// The name files state it by (`m`, `mm`).
    pub fn name(self) -> &'static str {
        match self {
            Units::Metres => "m",
            Units::Millimetres => "mm",
        }
    }
}

/// Why an STL file was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StlError {
    /// Zero bytes, or no facets.
    #[error("STL holds no triangles")]
    Empty,
    /// A binary STL shorter than its header says.
    #[error("binary STL is truncated: header promises {triangles} triangles ({expected} bytes) but the file has {got} bytes")]
    Truncated {
        /// Triangle count from the header.
        triangles: u32,
        /// Bytes that count needs (u64: on wasm32 a usize overflows at counts over 85 million).
        expected: u64,
        /// Bytes present.
        got: usize,
    },
    /// An ASCII STL that does not parse.
    #[error("ASCII STL line {line}: {message}")]
    Syntax {
        /// 1-based line number.
        line: usize,
        /// What was wrong.
        message: String,
    },
    /// A coordinate is NaN or infinite.
    #[error("STL triangle {0} has a NaN or infinite coordinate")]
    NonFinite(usize),
    /// The hull is implausibly large or small for the stated units.
    #[error("STL is {extent:.4} m across after scaling; a hull must be between {MIN_EXTENT} and {MAX_EXTENT} m (wrong --units?)")]
    AbsurdSize {
        /// Largest extent in metres.
        extent: f64,
    },
    /// Parsed, but not a closed manifold hull.
    #[error("STL is not a valid hull: {0}")]
    Invalid(#[from] Invalid),
}

/// Smallest accepted hull extent, metres.
pub const MIN_EXTENT: f64 = 0.01;
/// Largest accepted hull extent, metres.
pub const MAX_EXTENT: f64 = 50.0;

/// The unit an STL states in its header (a binary file's 80 bytes, an ASCII file's `solid`
/// line): `units mm` or `units m` as this crate writes them, or `unit` / `units` with `=` or
/// `:` and a unit's name, in any case.
pub fn stated_units(bytes: &[u8]) -> Option<Units> {
    let head = if looks_binary(bytes) {
        &bytes[..80]
    } else {
        &bytes[..bytes.iter().position(|&b| b == b'\n').unwrap_or(bytes.len()).min(256)]
    };
    let text = String::from_utf8_lossy(head).to_ascii_lowercase();
    let at = text.find("unit")?;
    let rest = text[at + 4..].trim_start_matches('s').trim_start_matches([' ', '\t', '=', ':']);
    let word: String = rest.chars().take_while(|c| c.is_ascii_alphabetic()).collect();
    match word.as_str() {
        "mm" | "millimetre" | "millimetres" | "millimeter" | "millimeters" => Some(Units::Millimetres),
        "m" | "metre" | "metres" | "meter" | "meters" => Some(Units::Metres),
        _ => None,
    }
}

/// The units to read an STL in when none is given (the one rule of the page and every
/// command): the unit its header states ([`stated_units`]); else millimetres, what slicers, CAD
/// and this project's files for people use; else metres where millimetres would make it
/// smaller than any hull ([`MIN_EXTENT`]).
pub fn detect_units(bytes: &[u8]) -> Result<Units, StlError> {
    if let Some(units) = stated_units(bytes) {
        return Ok(units);
    }
    let mesh = parse_stl(bytes, Units::Millimetres)?;
    let (lo, hi) = mesh.bounds().ok_or(StlError::Empty)?;
    let extent = (0..3).map(|k| (hi[k] - lo[k]) as f64).fold(0.0, f64::max);
    Ok(if extent < MIN_EXTENT { Units::Metres } else { Units::Millimetres })
}

/// Parses binary or ASCII STL into a welded mesh (shared corners merged by exact position),
/// scaled to metres. Collapsed triangles (two corners at one point) are dropped. Checks the
/// bytes, not the topology.
pub fn parse_stl(bytes: &[u8], units: Units) -> Result<TriMesh, StlError> {
    let soup = if looks_binary(bytes) {
        parse_binary(bytes)?
    } else if bytes.len() >= 5 && bytes[..5].eq_ignore_ascii_case(b"solid") {
        parse_ascii(bytes)?
    } else if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]);
        return Err(StlError::Truncated { triangles: n, expected: binary_size(n), got: bytes.len() });
    } else if bytes.is_empty() {
        return Err(StlError::Empty);
    } else {
        return Err(StlError::Truncated { triangles: 0, expected: 84, got: bytes.len() });
    };
    if soup.is_empty() {
        return Err(StlError::Empty);
    }
    if let Some(t) = soup.iter().position(|tri| tri.iter().flatten().any(|c| !c.is_finite())) {
        return Err(StlError::NonFinite(t));
    }
    let s = units.scale();
    let mut index: HashMap<[u32; 3], u32> = HashMap::new();
    let mut mesh = TriMesh::default();
    for tri in &soup {
        let ids = tri.map(|p| {
            let p = [p[0] * s, p[1] * s, p[2] * s];
            *index.entry(p.map(|c| (c + 0.0).to_bits())).or_insert_with(|| {
                mesh.positions.push(p);
                (mesh.positions.len() - 1) as u32
            })
        });
        if ids[0] != ids[1] && ids[1] != ids[2] && ids[0] != ids[2] {
            mesh.triangles.push(ids);
        }
    }
    if mesh.triangles.is_empty() {
        return Err(StlError::Empty);
    }
    Ok(mesh)
}

/// Parses an STL and checks it is a usable hull: plausible size, closed, manifold, outward,
/// not self-intersecting.
pub fn read_hull_stl(bytes: &[u8], units: Units) -> Result<TriMesh, StlError> {
    let mesh = parse_stl(bytes, units)?;
    let (lo, hi) = mesh.bounds().ok_or(StlError::Empty)?;
    let extent = (0..3).map(|k| (hi[k] - lo[k]) as f64).fold(0.0, f64::max);
    if !(MIN_EXTENT..=MAX_EXTENT).contains(&extent) {
        return Err(StlError::AbsurdSize { extent });
    }
    validity::check(&mesh)?;
    Ok(mesh)
}

fn looks_binary(bytes: &[u8]) -> bool {
    if bytes.len() < 84 {
        return false;
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]);
    // Binary files may also start with "solid"; the exact size decides.
    bytes.len() as u64 == binary_size(n) || !bytes[..5].eq_ignore_ascii_case(b"solid")
}

/// The size of a binary STL with `n` triangles, in u64 so that a header's count cannot wrap it.
fn binary_size(n: u32) -> u64 {
    84 + 50 * u64::from(n)
}

fn parse_binary(bytes: &[u8]) -> Result<Vec<[Vec3; 3]>, StlError> {
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]);
    let expected = binary_size(n);
    if (bytes.len() as u64) < expected {
        return Err(StlError::Truncated { triangles: n, expected, got: bytes.len() });
    }
    let f = |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    Ok((0..n as usize)
        .map(|t| {
            let base = 84 + 50 * t + 12;
            [0, 1, 2].map(|c| {
                let o = base + 12 * c;
                [f(o), f(o + 4), f(o + 8)]
            })
        })
        .collect())
}

fn parse_ascii(bytes: &[u8]) -> Result<Vec<[Vec3; 3]>, StlError> {
    let text = std::str::from_utf8(bytes).map_err(|e| StlError::Syntax {
        line: 1 + bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count(),
        message: "not UTF-8 text".into(),
    })?;
    let mut soup = Vec::new();
    let mut corners: Vec<Vec3> = Vec::new();
    let mut in_facet = false;
    for (i, line) in text.lines().enumerate() {
        let err = |message: &str| StlError::Syntax { line: i + 1, message: message.to_string() };
        let mut words = line.split_whitespace();
        match words.next() {
            Some("facet") => {
                if in_facet {
                    return Err(err("'facet' inside a facet"));
                }
                in_facet = true;
                corners.clear();
            }
            Some("vertex") => {
                if !in_facet {
                    return Err(err("'vertex' outside a facet"));
                }
                let c: Vec<f32> = words
                    .map(|w| w.parse::<f32>().map_err(|_| err(&format!("bad number '{w}'"))))
                    .collect::<Result<_, _>>()?;
                if c.len() != 3 {
                    return Err(err("a vertex needs three coordinates"));
                }
                corners.push([c[0], c[1], c[2]]);
            }
            Some("endfacet") => {
                if corners.len() != 3 {
                    return Err(err(&format!("facet has {} vertices, not 3", corners.len())));
                }
                soup.push([corners[0], corners[1], corners[2]]);
                in_facet = false;
            }
            Some("solid") | Some("outer") | Some("endloop") | Some("endsolid") | None => {}
            Some(w) => return Err(err(&format!("unexpected '{w}'"))),
        }
    }
    if in_facet {
        return Err(StlError::Syntax {
            line: text.lines().count(),
            message: "file ends inside a facet (truncated)".into(),
        });
    }
    Ok(soup)
}

fn facet_normal(c: [Vec3; 3]) -> Vec3 {
    let n = cross(sub(c[1], c[0]), sub(c[2], c[0]));
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-30);
    [(n[0] / l) as f32, (n[1] / l) as f32, (n[2] / l) as f32]
}

/// Binary STL with facet normals, coordinates in `units`.
pub fn write_stl_binary(mesh: &TriMesh, units: Units) -> Vec<u8> {
    let s = 1.0 / units.scale();
    let mut out = Vec::with_capacity(84 + 50 * mesh.triangles.len());
    let mut header = [b' '; 80];
    let label = format!("glidewright hull, units {}", units.name());
    header[..label.len()].copy_from_slice(label.as_bytes());
    out.extend_from_slice(&header);
    out.extend_from_slice(&(mesh.triangles.len() as u32).to_le_bytes());
    for t in 0..mesh.triangles.len() {
        let c = mesh.corners(t);
        for v in std::iter::once(facet_normal(c)).chain(c.iter().map(|p| p.map(|x| x * s))) {
            for x in v {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

/// ASCII STL, one solid named `name`, coordinates in `units`.
pub fn write_stl_ascii(mesh: &TriMesh, name: &str, units: Units) -> String {
    let s = 1.0 / units.scale();
    // The unit in the `solid` line, where readers that know it ([`stated_units`]) find it.
    let mut out = format!("solid {name} units {}\n", units.name());
    for t in 0..mesh.triangles.len() {
        let c = mesh.corners(t);
        let n = facet_normal(c);
        let _ = writeln!(out, "  facet normal {:e} {:e} {:e}\n    outer loop", n[0], n[1], n[2]);
        for p in c {
            let _ = writeln!(out, "      vertex {:e} {:e} {:e}", p[0] * s, p[1] * s, p[2] * s);
        }
        out.push_str("    endloop\n  endfacet\n");
    }
    let _ = writeln!(out, "endsolid {name}");
    out
}

/// Wavefront OBJ (positions and faces), coordinates in `units`.
pub fn write_obj(mesh: &TriMesh, units: Units) -> String {
    let s = 1.0 / units.scale();
    let mut out = format!("# glidewright hull, units {}\n", units.name());
    for p in &mesh.positions {
        let _ = writeln!(out, "v {} {} {}", p[0] * s, p[1] * s, p[2] * s);
    }
    for t in &mesh.triangles {
        let _ = writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Ellipsoid;

    fn hull() -> TriMesh {
        Ellipsoid { resolution: 2, ..Ellipsoid::default() }.mesh()
    }

    #[test]
    fn binary_and_ascii_round_trip() {
        let m = hull();
        // Welding renumbers vertices; the triangles' corners must come back bit for bit.
        let back = read_hull_stl(&write_stl_binary(&m, Units::Metres), Units::Metres).unwrap();
        assert_eq!(back.positions.len(), m.positions.len());
        assert!((0..m.triangles.len()).all(|t| back.corners(t) == m.corners(t)));
        let ascii = write_stl_ascii(&m, "hull", Units::Millimetres);
        let back = read_hull_stl(ascii.as_bytes(), Units::Millimetres).unwrap();
        assert_eq!(back.triangles.len(), m.triangles.len());
        for t in 0..m.triangles.len() {
            for (a, b) in back.corners(t).iter().zip(m.corners(t)) {
                assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-6));
            }
        }
        assert_eq!(write_obj(&m, Units::Metres).lines().filter(|l| l.starts_with("f ")).count(), m.triangles.len());
    }

    #[test]
    fn units_are_read_from_the_header_else_by_the_size_rule() {
        let m = hull();
        for units in [Units::Metres, Units::Millimetres] {
            // What this crate writes says its unit, in both kinds of STL.
            assert_eq!(stated_units(&write_stl_binary(&m, units)), Some(units));
            assert_eq!(stated_units(write_stl_ascii(&m, "hull", units).as_bytes()), Some(units));
            assert_eq!(detect_units(&write_stl_binary(&m, units)), Ok(units));
        }
        // Other tools' spellings.
        assert_eq!(stated_units(b"solid part UNITS=MM\n"), Some(Units::Millimetres));
        assert_eq!(stated_units(b"solid part unit: meters\n"), Some(Units::Metres));
        assert_eq!(stated_units(b"solid part\n"), None);
        assert_eq!(stated_units(b"solid part units furlongs\n"), None);
        // A header that says nothing: millimetres, unless that makes a hull under 1 cm.
        let unlabelled = |units: Units| {
            let mut bytes = write_stl_binary(&m, units);
            bytes[..80].fill(b' ');
            bytes
        };
        assert_eq!(stated_units(&unlabelled(Units::Metres)), None);
        assert_eq!(detect_units(&unlabelled(Units::Metres)), Ok(Units::Metres));
        assert_eq!(detect_units(&unlabelled(Units::Millimetres)), Ok(Units::Millimetres));
        assert_eq!(detect_units(b"not an stl"), Err(StlError::Truncated { triangles: 0, expected: 84, got: 10 }));
    }

    #[test]
    fn every_malformed_class_is_refused_with_its_message() {
        let m = hull();
        let good = write_stl_binary(&m, Units::Metres);
        let err = |b: &[u8]| read_hull_stl(b, Units::Metres).unwrap_err();

        assert_eq!(err(&[]), StlError::Empty);
        let e = err(&good[..good.len() - 7]);
        assert!(matches!(e, StlError::Truncated { .. }), "{e}");
        assert!(e.to_string().contains("truncated"));

        // The "unknown" count some writers leave: 4.3e9 triangles would wrap a 32-bit usize.
        let mut huge = good[..100].to_vec();
        huge[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(err(&huge), StlError::Truncated { triangles: u32::MAX, .. }));

        let mut zero = good[..84].to_vec();
        zero[80..84].copy_from_slice(&0u32.to_le_bytes());
        assert_eq!(err(&zero), StlError::Empty);

        let mut nan = good.clone();
        nan[84 + 50 * 5 + 12..84 + 50 * 5 + 16].copy_from_slice(&f32::NAN.to_le_bytes());
        assert_eq!(err(&nan), StlError::NonFinite(5));

        let e = err(write_stl_ascii(&m, "x", Units::Metres).replace("vertex 5", "vertex five").as_bytes());
        assert!(matches!(e, StlError::Syntax { .. }), "{e}");
        let ascii = write_stl_ascii(&m, "x", Units::Metres);
        let e = err(&ascii.as_bytes()[..ascii.len() / 2]);
        assert!(e.to_string().contains("ASCII STL"), "{e}");

        // Millimetre file read as metres: 1100 m.
        let mm = write_stl_binary(&m, Units::Millimetres);
        let e = err(&mm);
        assert!(matches!(e, StlError::AbsurdSize { .. }), "{e}");
        assert!(e.to_string().contains("--units"));

        let mut open = m.clone();
        open.triangles.truncate(open.triangles.len() - 1);
        let e = err(&write_stl_binary(&open, Units::Metres));
        assert!(matches!(e, StlError::Invalid(Invalid::Open(..))), "{e}");

        let mut doubled = m.clone();
        doubled.triangles.push(m.triangles[0]);
        let e = err(&write_stl_binary(&doubled, Units::Metres));
        assert!(matches!(e, StlError::Invalid(Invalid::NonManifoldEdge(..) | Invalid::Inconsistent(..))), "{e}");
    }
}
