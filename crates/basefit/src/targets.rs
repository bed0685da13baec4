//! The 20 target surfaces, generated in code.
//!
//! Every target is a loft along x: at each station `s` in [0, 1] (nose to tail) a cross-section
//! that is a superellipse (half-width, half-height, exponent, vertical offset) plus fins: smooth
//! radial bumps at given angles around the section (0 = up, pi/2 = +y), mirrored in y. This one
//! family covers torpedoes, wings (very flat sections), animals with dorsal fins and flippers,
//! and boxy bodies, and always meshes into a closed, symmetric surface. All targets are 1.1 m
//! long, like the rest ellipsoid. Proportions and their sources are in each target's `source`.

use std::f64::consts::PI;

use glidewright_hull::TriMesh;

/// Body length of every target (m).
pub const LENGTH: f64 = 1.1;

/// A fin: a radial bump on the cross-section.
#[derive(Clone, Copy, Debug)]
pub struct Fin {
    /// Angle around the section from +z towards +y (rad); mirrored to -angle.
    pub angle: f64,
    /// How far the fin reaches beyond the body surface (m).
    pub reach: f64,
    /// Angular half-width of the fin at its root (rad): its thickness.
    pub width: f64,
}

/// One cross-section.
#[derive(Clone, Debug, Default)]
pub struct Section {
    /// Half extent in y (m).
    pub half_width: f64,
    /// Half extent in z (m).
    pub half_height: f64,
    /// Superellipse exponent: 2 ellipse, > 2 boxy, < 2 lens-like.
    pub exponent: f64,
    /// Vertical offset of the section centre (m).
    pub z_centre: f64,
    /// Fins on this section.
    pub fins: Vec<Fin>,
}

/// A target shape.
pub struct Target {
    /// Identifier.
    pub name: &'static str,
    /// `animal` or `vehicle`.
    pub kind: &'static str,
    /// Where the proportions come from.
    pub source: &'static str,
    /// Cross-section at station `s`.
    pub section: fn(f64) -> Section,
}

/// Smooth (cosine-eased) interpolation through knots `(s, value)`, constant outside.
pub fn ease(s: f64, knots: &[(f64, f64)]) -> f64 {
    if s <= knots[0].0 {
        return knots[0].1;
    }
    for w in knots.windows(2) {
        let ((s0, v0), (s1, v1)) = (w[0], w[1]);
        if s <= s1 {
            let u = ((s - s0) / (s1 - s0)).clamp(0.0, 1.0);
            let e = 0.5 - 0.5 * (PI * u).cos();
            return v0 + (v1 - v0) * e;
        }
    }
    knots[knots.len() - 1].1
}

/// Nose-body-tail profile in [0, 1]: rises like `(1-(1-u)^2)^nose` to 1 at `s_max`, falls
/// like `(1-u^2)^tail` to 0 at the tail. `nose = 0.5` is an elliptic nose.
pub fn profile(s: f64, s_max: f64, nose: f64, tail: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    if s < s_max {
        let u = s / s_max;
        (1.0 - (1.0 - u).powi(2)).max(0.0).powf(nose)
    } else {
        let u = (s - s_max) / (1.0 - s_max);
        (1.0 - u * u).max(0.0).powf(tail)
    }
}

/// Myring's torpedo profile (radius / max radius) with nose length `a`, tail length `c` as
/// fractions of length, nose exponent `n` and tail half-angle `theta` (rad). `d` is the
/// diameter / length, needed for the tail cubic.
pub fn myring(s: f64, a: f64, c: f64, n: f64, theta: f64, d: f64) -> f64 {
    if s < a {
        (1.0 - ((s - a) / a).powi(2)).max(0.0).powf(1.0 / n)
    } else if s <= 1.0 - c {
        1.0
    } else {
        let x = s - (1.0 - c);
        let r = d / 2.0 - (3.0 * d / (2.0 * c * c) - theta.tan() / c) * x * x
            + (d / (c * c * c) - theta.tan() / (c * c)) * x * x * x;
        (r / (d / 2.0)).max(0.0)
    }
}

/// A round body section of radius `r` (m).
fn round(r: f64) -> Section {
    Section { half_width: r, half_height: r, exponent: 2.0, ..Default::default() }
}

/// A fin that exists between stations `s0` and `s1`, peaking in reach at `s_peak`.
fn fin(s: f64, s0: f64, s_peak: f64, s1: f64, angle: f64, reach: f64, width: f64) -> Option<Fin> {
    if s <= s0 || s >= s1 {
        return None;
    }
    let k = if s < s_peak { ease(s, &[(s0, 0.0), (s_peak, 1.0)]) } else { ease(s, &[(s_peak, 1.0), (s1, 0.0)]) };
    Some(Fin { angle, reach: reach * k, width })
}

/// Shorthand: a section with fins.
fn with(mut sec: Section, fins: impl IntoIterator<Item = Option<Fin>>) -> Section {
    sec.fins.extend(fins.into_iter().flatten());
    sec
}

const L: f64 = LENGTH;
const DEG: f64 = PI / 180.0;

/// The 20 base shapes, in the library's order.
pub fn all() -> Vec<Target> {
    vec![
        Target {
            name: "myring_torpedo",
            kind: "vehicle",
            source: "REMUS 100 Myring hull (Prestero 2001): a/l 0.144, c/l 0.407, d/l 0.144, n 2, tail 25 deg",
            section: |s| round(0.5 * 0.144 * L * myring(s, 0.144, 0.407, 2.0, 25.0 * DEG, 0.144)),
        },
        Target {
            name: "slocum_glider",
            kind: "vehicle",
            source: "Slocum G2: hull 1.5 m x 0.22 m (d/l 0.147), 1.0 m swept wings at mid-aft, vertical fin (Teledyne Webb specs)",
            section: |s| {
                let r = 0.5 * 0.147 * L * myring(s, 0.12, 0.25, 2.0, 20.0 * DEG, 0.147);
                with(round(r), [
                    fin(s, 0.42, 0.52, 0.66, 90.0 * DEG, 0.5 * 0.67 * L - r, 0.12),
                    fin(s, 0.80, 0.95, 1.0, 0.0, 0.09 * L, 0.15),
                ])
            },
        },
        Target {
            name: "seaglider",
            kind: "vehicle",
            source: "Seaglider: 1.8 m low-drag fairing, max diameter 0.30 m aft of mid (d/l 0.167 at 0.6 l), 1.0 m wings (Eriksen et al. 2001)",
            section: |s| {
                let r = 0.5 * 0.167 * L * profile(s, 0.6, 0.55, 1.6);
                with(round(r), [fin(s, 0.45, 0.55, 0.7, 90.0 * DEG, 0.5 * 0.56 * L - r, 0.1)])
            },
        },
        Target {
            name: "blended_wing_body",
            kind: "vehicle",
            source: "Blended wing body after Boeing X-48B proportions: span/length 1.7, centre body t/c 0.17, outer wing t/c 0.1",
            section: |s| Section {
                half_width: 0.5 * 1.7 * L * ease(s, &[(0.0, 0.08), (0.3, 0.35), (0.75, 1.0), (1.0, 0.7)]),
                half_height: 0.5 * 0.17 * L * profile(s, 0.35, 0.5, 1.0),
                exponent: 1.3,
                ..Default::default()
            },
        },
        Target {
            name: "flying_wing",
            kind: "vehicle",
            source: "Flying wing after Northrop B-2 proportions, span reduced to 1.5 x length: 33 deg leading-edge sweep, t/c 0.12 at the centre",
            section: |s| Section {
                half_width: 0.5 * 1.5 * L * ease(s, &[(0.0, 0.03), (0.8, 1.0), (1.0, 0.85)]),
                half_height: 0.5 * 0.12 * L * profile(s, 0.3, 0.5, 1.0),
                exponent: 1.6,
                ..Default::default()
            },
        },
        Target {
            name: "delta_wing",
            kind: "vehicle",
            source: "Slender delta wing, 60 deg leading-edge sweep (span/length 1.15), t/c 0.08 (classic delta-wing wind-tunnel models)",
            section: |s| Section {
                half_width: 0.5 * 1.15 * L * ease(s, &[(0.0, 0.02), (0.95, 1.0), (1.0, 0.9)]),
                half_height: 0.5 * 0.08 * L * profile(s, 0.55, 0.5, 0.6),
                exponent: 1.8,
                ..Default::default()
            },
        },
        Target {
            name: "manta_ray",
            kind: "animal",
            source: "Manta birostris: disc width / length 2.2 (Fish et al. 2016), thick centre body (0.12 l), thin pectoral wings peaking at 0.45 l",
            section: |s| {
                let half_width = 0.5 * 0.2 * L * profile(s, 0.4, 0.5, 0.8);
                Section {
                    half_width,
                    half_height: 0.5 * 0.12 * L * profile(s, 0.35, 0.5, 1.2),
                    exponent: 2.0,
                    // Wing tips at half the disc width from the axis.
                    fins: [fin(s, 0.05, 0.45, 0.85, 90.0 * DEG, 0.5 * 2.2 * L - half_width, 0.35)]
                        .into_iter()
                        .flatten()
                        .collect(),
                    ..Default::default()
                }
            },
        },
        Target {
            name: "dolphin",
            kind: "animal",
            source: "Bottlenose dolphin: fineness 5.0, max girth at 0.35 l (Fish 1993); dorsal fin, pectoral flippers, flukes span 0.27 l",
            section: |s| {
                let r = 0.5 * L / 5.0 * profile(s, 0.35, 0.6, 1.4);
                with(round(r), [
                    fin(s, 0.40, 0.5, 0.62, 0.0, 0.08 * L, 0.12),
                    fin(s, 0.22, 0.3, 0.40, 115.0 * DEG, 0.11 * L, 0.15),
                    fin(s, 0.86, 0.96, 1.0, 90.0 * DEG, 0.135 * L, 0.2),
                ])
            },
        },
        Target {
            name: "seal",
            kind: "animal",
            source: "Harbour seal: fineness 4.0, max diameter at 0.4 l, slightly wider than deep (Fish et al. 1988); hind flippers as a horizontal tail",
            section: |s| {
                let p = profile(s, 0.4, 0.55, 1.2);
                with(
                    Section {
                        half_width: 0.5 * L / 4.0 * 1.1 * p,
                        half_height: 0.5 * L / 4.0 * 0.9 * p,
                        exponent: 2.0,
                        ..Default::default()
                    },
                    [fin(s, 0.85, 0.97, 1.0, 90.0 * DEG, 0.08 * L, 0.3)],
                )
            },
        },
        Target {
            name: "penguin",
            kind: "animal",
            source: "Gentoo penguin: fineness 4.5, max thickness at 0.4 l (Bannasch 1994); flippers span 0.45 l at 0.35 l",
            section: |s| {
                let r = 0.5 * L / 4.5 * profile(s, 0.4, 0.5, 1.0);
                with(round(r), [fin(s, 0.25, 0.33, 0.5, 95.0 * DEG, 0.16 * L, 0.15)])
            },
        },
        Target {
            name: "sea_turtle",
            kind: "animal",
            source: "Green turtle: carapace length/width 1.3, depth 0.35 of width (Wyneken 2001); fore flippers span 1.6 x carapace width",
            section: |s| {
                let p = profile(s, 0.45, 0.5, 0.8);
                with(
                    Section {
                        half_width: 0.5 * L / 1.3 * p,
                        half_height: 0.5 * L / 1.3 * 0.35 * p,
                        exponent: 2.2,
                        ..Default::default()
                    },
                    [fin(s, 0.15, 0.3, 0.45, 90.0 * DEG, 0.3 * L, 0.2)],
                )
            },
        },
        Target {
            name: "shark",
            kind: "animal",
            source: "Shortfin mako: fineness 5.5, max girth at 0.38 l; dorsal 0.12 l, pectorals 0.18 l, vertical caudal lobes (Compagno 2001)",
            section: |s| {
                let r = 0.5 * L / 5.5 * profile(s, 0.38, 0.5, 1.3);
                with(round(r), [
                    fin(s, 0.35, 0.42, 0.55, 0.0, 0.12 * L, 0.12),
                    fin(s, 0.22, 0.3, 0.42, 120.0 * DEG, 0.18 * L, 0.12),
                    fin(s, 0.88, 0.99, 1.0, 0.0, 0.14 * L, 0.2),
                    fin(s, 0.88, 0.99, 1.0, 180.0 * DEG, 0.1 * L, 0.2),
                ])
            },
        },
        Target {
            name: "ocean_sunfish",
            kind: "animal",
            source: "Mola mola: body depth 0.9 l, width 0.25 l, dorsal and anal fins reaching 0.4 l beyond the body, truncated clavus (Watanabe and Sato 2008)",
            section: |s| {
                let p = profile(s, 0.45, 0.5, 0.4);
                with(
                    Section {
                        half_width: 0.5 * 0.25 * L * p,
                        half_height: 0.5 * 0.9 * L * p,
                        exponent: 2.0,
                        ..Default::default()
                    },
                    [
                        fin(s, 0.5, 0.75, 0.95, 0.0, 0.35 * L, 0.12),
                        fin(s, 0.5, 0.75, 0.95, 180.0 * DEG, 0.35 * L, 0.12),
                    ],
                )
            },
        },
        Target {
            name: "boxfish",
            kind: "animal",
            source: "Yellow boxfish (Ostracion cubicus): boxy carapace, fineness 3, width 0.33 l, depth 0.35 l (Bartol et al. 2005)",
            section: |s| {
                let p = profile(s, 0.4, 0.35, 0.9);
                Section {
                    half_width: 0.5 * 0.33 * L * p,
                    half_height: 0.5 * 0.35 * L * p,
                    exponent: 4.0,
                    ..Default::default()
                }
            },
        },
        Target {
            name: "cuttlefish",
            kind: "animal",
            source: "Common cuttlefish: mantle width 0.45 l, depth 0.22 l, lateral fins along the mantle (Reid et al. 2005), arms tapering forward",
            section: |s| {
                let p = profile(s, 0.55, 0.9, 0.6);
                with(
                    Section {
                        half_width: 0.5 * 0.45 * L * p,
                        half_height: 0.5 * 0.22 * L * p,
                        exponent: 2.0,
                        ..Default::default()
                    },
                    [fin(s, 0.25, 0.6, 0.98, 90.0 * DEG, 0.05 * L, 0.25)],
                )
            },
        },
        Target {
            name: "x_wing_glider",
            kind: "vehicle",
            source: "Four-wing (X) glider: fineness 8 body, four wings at 45 deg, span 0.5 l each pair (after X-configuration AUV gliders)",
            section: |s| {
                let r = 0.5 * L / 8.0 * myring(s, 0.15, 0.3, 2.0, 20.0 * DEG, 0.125);
                with(round(r), [
                    fin(s, 0.40, 0.52, 0.68, 45.0 * DEG, 0.25 * L - r, 0.12),
                    fin(s, 0.40, 0.52, 0.68, 135.0 * DEG, 0.25 * L - r, 0.12),
                ])
            },
        },
        Target {
            name: "airship",
            kind: "vehicle",
            source: "US Navy Akron (ZRS-4) hull: fineness 5.9, max diameter at 0.4 l; cruciform tail fins 0.08 l (Freeman 1932)",
            section: |s| {
                let r = 0.5 * L / 5.9 * profile(s, 0.4, 0.5, 1.5);
                with(round(r), [
                    fin(s, 0.82, 0.92, 1.0, 0.0, 0.08 * L, 0.15),
                    fin(s, 0.82, 0.92, 1.0, 90.0 * DEG, 0.08 * L, 0.15),
                    fin(s, 0.82, 0.92, 1.0, 180.0 * DEG, 0.08 * L, 0.15),
                ])
            },
        },
        Target {
            name: "tuna",
            kind: "animal",
            source: "Bluefin tuna: fineness 4.5, max depth at 0.4 l, deeper than wide (0.8), lunate caudal fin span 0.25 l (Magnuson 1978)",
            section: |s| {
                let p = profile(s, 0.4, 0.55, 1.6);
                with(
                    Section {
                        half_width: 0.5 * L / 4.5 * 0.8 * p,
                        half_height: 0.5 * L / 4.5 * p,
                        exponent: 2.0,
                        ..Default::default()
                    },
                    [
                        fin(s, 0.3, 0.38, 0.5, 0.0, 0.06 * L, 0.12),
                        fin(s, 0.9, 0.99, 1.0, 0.0, 0.13 * L, 0.25),
                        fin(s, 0.9, 0.99, 1.0, 180.0 * DEG, 0.13 * L, 0.25),
                    ],
                )
            },
        },
        Target {
            name: "humpback_whale",
            kind: "animal",
            source: "Humpback whale: fineness 4.2, max girth at 0.35 l, pectoral flippers one third of body length (Fish and Battle 1995), flukes 0.3 l",
            section: |s| {
                let r = 0.5 * L / 4.2 * profile(s, 0.35, 0.5, 1.4);
                with(round(r), [
                    fin(s, 0.25, 0.32, 0.45, 110.0 * DEG, 0.3 * L, 0.15),
                    fin(s, 0.88, 0.97, 1.0, 90.0 * DEG, 0.15 * L, 0.2),
                ])
            },
        },
        Target {
            name: "albacore_submarine",
            kind: "vehicle",
            source: "USS Albacore teardrop hull: fineness 7.4, max diameter at 0.3 l; sail 0.04 l high at 0.25 l (Gabler 1986)",
            section: |s| {
                let r = 0.5 * L / 7.4 * profile(s, 0.3, 0.45, 1.5);
                with(round(r), [fin(s, 0.18, 0.26, 0.36, 0.0, 0.04 * L, 0.1)])
            },
        },
    ]
}

impl Target {
    /// The target surface as a closed mesh: `stations` along x (denser at the ends) and
    /// `segments` around; poles at nose and tail.
    pub fn mesh(&self, stations: usize, segments: usize) -> TriMesh {
        let (n, m) = (stations, segments);
        let x_of = |s: f64| (-L / 2.0 + L * s) as f32;
        let mut rings = Vec::with_capacity(n * m);
        for k in 1..=n {
            let s = 0.5 - 0.5 * (PI * k as f64 / (n + 1) as f64).cos();
            let sec = (self.section)(s);
            for j in 0..m {
                let (y, z) = section_point(&sec, 2.0 * PI * j as f64 / m as f64, j, m);
                rings.push([x_of(s), y as f32, z as f32]);
            }
        }
        let (nose, tail) = ((self.section)(0.0), (self.section)(1.0));
        TriMesh::from_rings([x_of(0.0), 0.0, nose.z_centre as f32], rings, m, [x_of(1.0), 0.0, tail.z_centre as f32])
    }
}

/// Point `j` of `m` around a section, at parameter `t`; exact mirror images for `j` and `m - j`.
fn section_point(sec: &Section, t: f64, j: usize, m: usize) -> (f64, f64) {
    if j > m / 2 {
        let (y, z) = section_point(sec, 2.0 * PI * (m - j) as f64 / m as f64, m - j, m);
        return (-y, z);
    }
    let e = 2.0 / sec.exponent;
    let (st, ct) = t.sin_cos();
    let y = sec.half_width * st.abs().powf(e) * st.signum();
    let z = sec.half_height * ct.abs().powf(e) * ct.signum();
    let r = (y * y + z * z).sqrt();
    let phi = y.atan2(z);
    let mut extra = 0.0;
    for f in &sec.fins {
        for a in [f.angle, -f.angle] {
            let mut d = (phi - a).abs();
            if d > PI {
                d = 2.0 * PI - d;
            }
            let u = d / f.width;
            if u < 1.0 {
                extra += f.reach * (0.5 + 0.5 * (PI * u).cos());
            }
            if f.angle == 0.0 || (f.angle - PI).abs() < 1e-12 {
                break; // on the plane: its mirror is itself
            }
        }
    }
    if r < 1e-12 {
        return (0.0, sec.z_centre);
    }
    let k = (r + extra) / r;
    (y * k, sec.z_centre + z * k)
}
