//! The data set's two files, `cfd.csv` ([`DataRow`]) and `failures.csv` ([`FailureRow`]): their
//! columns, and the one codec that writes and reads them.
//!
//! The runner writes rows with [`DataRow::to_fields`] and everything else reads them back with
//! [`read_rows`], so a column is named, ordered and formatted in one place. A file whose header is
//! not [`row_header`] is refused with the first column that differs: the data set has one layout,
//! and a reader that looked columns up by name would quietly accept a file it half understands.

use std::path::Path;

use glidewright_hull::PARAMS;

use crate::case::Pipeline;
use crate::runner::RunnerError;

/// The fixed columns of `cfd.csv`, in order; the design vector's `p0` .. `p94` follow.
pub const ROW_COLUMNS: [&str; 36] = [
    "shape_id",
    "source",
    "layout_version",
    "aoa_deg",
    "cd",
    "cl",
    "cm",
    "cd_std",
    "cl_std",
    "cm_std",
    "converged",
    "retried",
    "iterations",
    "iterations_per_try",
    "cells",
    "mesh_level",
    "turbulence",
    "re",
    "speed",
    "rho",
    "nu",
    "ref_area",
    "ref_length",
    "cofr_x",
    "cofr_y",
    "cofr_z",
    "res_ux",
    "res_uy",
    "res_uz",
    "res_p",
    "res_k",
    "res_omega",
    "mesh_seconds",
    "solve_seconds",
    "openfoam_version",
    "pipeline",
];

/// The columns before `pipeline` was added: a file of this layout is read as pipeline 1's rows
/// and rewritten in today's by the runner before it appends ([`upgrade_rows`]).
const PREVIOUS_ROW_COLUMNS: usize = 35;

/// The solver fields whose final initial residuals a row records, in the order of its `res_*`
/// columns (a laminar row has no `k` or `omega`).
pub const RESIDUAL_FIELDS: [&str; 6] = ["Ux", "Uy", "Uz", "p", "k", "omega"];

/// Columns of `cfd.csv`.
pub fn row_header() -> Vec<String> {
    header_of(&ROW_COLUMNS)
}

fn header_of(fixed: &[&str]) -> Vec<String> {
    fixed.iter().map(|s| s.to_string()).chain((0..PARAMS).map(|i| format!("p{i}"))).collect()
}

/// The header of `cfd.csv` before the `pipeline` column.
fn previous_row_header() -> Vec<String> {
    header_of(&ROW_COLUMNS[..PREVIOUS_ROW_COLUMNS])
}

/// Columns of `failures.csv`.
pub const FAILURE_COLUMNS: [&str; 7] =
    ["shape_id", "source", "aoa_deg", "stage", "reason", "mesh_level", "openfoam_version"];

/// Columns of `failures.csv`, as the runner's CSV log takes them.
pub fn failure_header() -> Vec<String> {
    FAILURE_COLUMNS.map(String::from).to_vec()
}

/// One row of `cfd.csv`: one solved angle of one shape, with the settings and provenance that
/// travel with it.
#[derive(Clone, Debug, PartialEq)]
pub struct DataRow {
    /// Shape id.
    pub shape_id: String,
    /// base / morph / sample / design / stl.
    pub source: String,
    /// Design-vector layout of `params` (the hull crate's `LAYOUT_VERSION`).
    pub layout_version: u32,
    /// Angle of attack (deg).
    pub aoa_deg: f64,
    /// Coefficients and their spread over the averaging window.
    pub cd: f64,
    /// See `cd`.
    pub cl: f64,
    /// See `cd`.
    pub cm: f64,
    /// See `cd`.
    pub cd_std: f64,
    /// See `cd`.
    pub cl_std: f64,
    /// See `cd`.
    pub cm_std: f64,
    /// Settled (see `AngleResult::converged`).
    pub converged: bool,
    /// Settled only on the robust retry.
    pub retried: bool,
    /// Iterations of the try that counted.
    pub iterations: usize,
    /// simpleFoam iterations per try (the setting).
    pub iterations_per_try: usize,
    /// Cells of the mesh.
    pub cells: usize,
    /// Mesh level name.
    pub mesh_level: String,
    /// Physics model name.
    pub turbulence: String,
    /// Reynolds number on the reference length.
    pub re: f64,
    /// Freestream speed (m/s), density (kg/m^3), kinematic viscosity (m^2/s).
    pub speed: f64,
    /// See `speed`.
    pub rho: f64,
    /// See `speed`.
    pub nu: f64,
    /// Reference area (m^2) and length (m) of the coefficients.
    pub ref_area: f64,
    /// See `ref_area`.
    pub ref_length: f64,
    /// Centre of the pitching moment (m).
    pub moment_centre: [f64; 3],
    /// Final initial residual of each of [`RESIDUAL_FIELDS`], where the solver has the field.
    pub residuals: [Option<f64>; 6],
    /// Seconds of meshing (this row's share of its shape's mesh) and of solving.
    pub mesh_seconds: f64,
    /// See `mesh_seconds`.
    pub solve_seconds: f64,
    /// The OpenFOAM that ran it, as its log names it.
    pub openfoam_version: String,
    /// The version of the pipeline that made it (1 for the rows of a file from before the
    /// column).
    pub pipeline: Pipeline,
    /// The design vector (empty for an STL shape).
    pub params: Vec<f64>,
}

impl DataRow {
    /// Meshing and solving, in seconds.
    pub fn seconds(&self) -> f64 {
        self.mesh_seconds + self.solve_seconds
    }

    /// The row's fields in [`row_header`]'s order, as the runner appends them.
    pub fn to_fields(&self) -> Vec<String> {
        let number = |x: f64| x.to_string();
        let mut v: Vec<String> = vec![
            self.shape_id.clone(),
            self.source.clone(),
            self.layout_version.to_string(),
            number(self.aoa_deg),
            number(self.cd),
            number(self.cl),
            number(self.cm),
            number(self.cd_std),
            number(self.cl_std),
            number(self.cm_std),
            self.converged.to_string(),
            self.retried.to_string(),
            self.iterations.to_string(),
            self.iterations_per_try.to_string(),
            self.cells.to_string(),
            self.mesh_level.clone(),
            self.turbulence.clone(),
            number(self.re),
            number(self.speed),
            number(self.rho),
            number(self.nu),
            number(self.ref_area),
            number(self.ref_length),
        ];
        v.extend(self.moment_centre.map(number));
        v.extend(self.residuals.map(|r| r.map(|x| format!("{x:e}")).unwrap_or_default()));
        // Hundredths of a second: the timings are the machine's noise below that.
        v.extend([format!("{:.2}", self.mesh_seconds), format!("{:.2}", self.solve_seconds)]);
        v.push(self.openfoam_version.clone());
        v.push(self.pipeline.to_string());
        // An STL shape has no design vector: its parameter columns stay empty.
        v.extend(self.params.iter().map(|&x| number(x)).chain(std::iter::repeat(String::new())).take(PARAMS));
        v
    }

    /// Parses one record of a file whose header is [`row_header`]; `at` names it in an error.
    pub fn from_fields(r: &csv::StringRecord, at: &RecordAt) -> Result<DataRow, RunnerError> {
        Self::parse(r, at, ROW_COLUMNS.len())
    }

    /// Parses one record of a file from before the `pipeline` column: pipeline 1 made it.
    fn from_previous_fields(r: &csv::StringRecord, at: &RecordAt) -> Result<DataRow, RunnerError> {
        Self::parse(r, at, PREVIOUS_ROW_COLUMNS)
    }

    /// A record whose fixed columns are the first `fixed` of [`ROW_COLUMNS`].
    fn parse(r: &csv::StringRecord, at: &RecordAt, fixed: usize) -> Result<DataRow, RunnerError> {
        let what = |field: &str| at.bad(field);
        if r.len() != fixed + PARAMS {
            return Err(what(&format!("{} fields, not {}", r.len(), fixed + PARAMS)));
        }
        let text = |k: usize| r[k].to_string();
        let parse = |k: usize| -> Result<f64, RunnerError> { r[k].parse().map_err(|_| what(ROW_COLUMNS[k])) };
        let count = |k: usize| -> Result<usize, RunnerError> { r[k].parse().map_err(|_| what(ROW_COLUMNS[k])) };
        let flag = |k: usize| match &r[k] {
            "true" => Ok(true),
            "false" => Ok(false),
            _ => Err(what(ROW_COLUMNS[k])),
        };
        let optional = |k: usize| -> Result<Option<f64>, RunnerError> {
            match &r[k] {
                "" => Ok(None),
                v => v.parse().map(Some).map_err(|_| what(ROW_COLUMNS[k])),
            }
        };
        let pipeline = match fixed > PREVIOUS_ROW_COLUMNS {
            true => {
                let k = PREVIOUS_ROW_COLUMNS;
                r[k].parse::<u32>().ok().and_then(|n| Pipeline::try_from(n).ok()).ok_or_else(|| what(ROW_COLUMNS[k]))?
            }
            false => Pipeline::One,
        };
        let first_param = fixed;
        let params: Vec<f64> = match r[first_param].is_empty() {
            true => Vec::new(),
            false => (first_param..first_param + PARAMS)
                .map(|k| r[k].parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| what("design parameter")))
                .collect::<Result<_, _>>()?,
        };
        Ok(DataRow {
            shape_id: text(0),
            source: text(1),
            layout_version: r[2].parse().map_err(|_| what(ROW_COLUMNS[2]))?,
            aoa_deg: parse(3)?,
            cd: parse(4)?,
            cl: parse(5)?,
            cm: parse(6)?,
            cd_std: parse(7)?,
            cl_std: parse(8)?,
            cm_std: parse(9)?,
            converged: flag(10)?,
            retried: flag(11)?,
            iterations: count(12)?,
            iterations_per_try: count(13)?,
            cells: count(14)?,
            mesh_level: text(15),
            turbulence: text(16),
            re: parse(17)?,
            speed: parse(18)?,
            rho: parse(19)?,
            nu: parse(20)?,
            ref_area: parse(21)?,
            ref_length: parse(22)?,
            moment_centre: [parse(23)?, parse(24)?, parse(25)?],
            residuals: [optional(26)?, optional(27)?, optional(28)?, optional(29)?, optional(30)?, optional(31)?],
            mesh_seconds: parse(32)?,
            solve_seconds: parse(33)?,
            openfoam_version: text(34),
            pipeline,
            params,
        })
    }
}

/// One line of `failures.csv`: a job that produced no row, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct FailureRow {
    /// Shape id.
    pub shape_id: String,
    /// base / morph / sample / design / stl.
    pub source: String,
    /// Angle of attack (deg).
    pub aoa_deg: f64,
    /// Where it failed: `refused` (the hull), `mesh` or `solve`.
    pub stage: String,
    /// What went wrong, on one line.
    pub reason: String,
    /// Mesh level name.
    pub mesh_level: String,
    /// The OpenFOAM that ran it (empty where none did: a refused shape).
    pub openfoam_version: String,
}

impl FailureRow {
    /// The fields in [`failure_header`]'s order.
    pub fn to_fields(&self) -> Vec<String> {
        vec![
            self.shape_id.clone(),
            self.source.clone(),
            self.aoa_deg.to_string(),
            self.stage.clone(),
            self.reason.replace('\n', " "),
            self.mesh_level.clone(),
            self.openfoam_version.clone(),
        ]
    }

    /// Parses one record of a file whose header is [`failure_header`].
    pub fn from_fields(r: &csv::StringRecord, at: &RecordAt) -> Result<FailureRow, RunnerError> {
        let what = |field: &str| at.bad(field);
        if r.len() != FAILURE_COLUMNS.len() {
            return Err(what(&format!("{} fields, not {}", r.len(), FAILURE_COLUMNS.len())));
        }
        Ok(FailureRow {
            shape_id: r[0].to_string(),
            source: r[1].to_string(),
            aoa_deg: r[2].parse().map_err(|_| what(FAILURE_COLUMNS[2]))?,
            stage: r[3].to_string(),
            reason: r[4].to_string(),
            mesh_level: r[5].to_string(),
            openfoam_version: r[6].to_string(),
        })
    }
}

/// Where a record is: the file and its line, for the error that says what in it is bad.
pub struct RecordAt<'a> {
    /// The file.
    pub path: &'a Path,
    /// Its line, counting the header as line 1.
    pub line: usize,
}

impl RecordAt<'_> {
    /// The error for a bad `field` here.
    pub fn bad(&self, field: &str) -> RunnerError {
        RunnerError::Table(format!("{} row {}: bad {field}", self.path.display(), self.line))
    }
}

/// Reads a CSV of `layout`'s header (or its previous one) with the layout's parser per record. A
/// last line without its newline (a row being appended, or torn by a kill that the next runner
/// start cuts off) is left out.
fn read<T>(path: &Path, layout: Layout<T>) -> Result<Vec<T>, RunnerError> {
    parse(path, std::fs::read(path)?, layout)
}

/// [`read`] of a file's `bytes` already in memory (`path` names it in errors).
fn parse<T>(path: &Path, mut bytes: Vec<u8>, layout: Layout<T>) -> Result<Vec<T>, RunnerError> {
    bytes.truncate(bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1));
    let mut reader = csv::Reader::from_reader(bytes.as_slice());
    let have = reader.headers()?;
    let (header, parse) = match layout.previous {
        Some((old, parse)) if have.iter().eq(old.iter().map(String::as_str)) => (old, parse),
        _ => (layout.header, layout.parse),
    };
    if let Some(k) = (0..header.len().max(have.len())).find(|&k| have.get(k) != header.get(k).map(String::as_str)) {
        return Err(RunnerError::Table(format!(
            "{}: column {} is {:?}, this build reads {:?}",
            path.display(),
            k + 1,
            have.get(k).unwrap_or("nothing"),
            header.get(k).map_or("nothing", String::as_str)
        )));
    }
    let mut out = Vec::new();
    for (line, record) in reader.records().enumerate() {
        let r = record?;
        out.push(parse(&r, &RecordAt { path, line: line + 2 })?);
    }
    Ok(out)
}

/// A file's columns and the parser of its records, with the one earlier layout it still reads.
struct Layout<T> {
    header: Vec<String>,
    parse: Parser<T>,
    previous: Option<(Vec<String>, Parser<T>)>,
}

type Parser<T> = fn(&csv::StringRecord, &RecordAt) -> Result<T, RunnerError>;

/// Reads `cfd.csv` (of today's layout or the one before the `pipeline` column).
pub fn read_rows(path: &Path) -> Result<Vec<DataRow>, RunnerError> {
    parse_rows(path, std::fs::read(path)?)
}

fn parse_rows(path: &Path, bytes: Vec<u8>) -> Result<Vec<DataRow>, RunnerError> {
    let previous = Some((previous_row_header(), DataRow::from_previous_fields as Parser<DataRow>));
    parse(path, bytes, Layout { header: row_header(), parse: DataRow::from_fields, previous })
}

/// Rewrites a `cfd.csv` of the layout before the `pipeline` column in today's, every row
/// pipeline 1's; returns whether it did. The new file replaces the old by a rename, so a kill
/// midway leaves the old one whole. A torn last line is left out, as every reader does.
pub fn upgrade_rows(path: &Path) -> Result<bool, RunnerError> {
    if !path.exists() {
        return Ok(false);
    }
    let bytes = std::fs::read(path)?;
    let previous = previous_row_header();
    let is_previous = csv::Reader::from_reader(bytes.as_slice())
        .headers()
        .is_ok_and(|have| have.iter().eq(previous.iter().map(String::as_str)));
    if !is_previous {
        return Ok(false);
    }
    let rows = parse_rows(path, bytes)?;
    let tmp = path.with_extension("csv.upgrading");
    {
        let mut w = csv::Writer::from_path(&tmp)?;
        w.write_record(row_header())?;
        for r in &rows {
            w.write_record(r.to_fields())?;
        }
        w.flush()?;
    }
    std::fs::rename(&tmp, path)?;
    Ok(true)
}

/// [`read_rows`], or no rows if the file does not exist yet (a data set not started).
pub fn read_rows_if_present(path: &Path) -> Result<Vec<DataRow>, RunnerError> {
    match path.exists() {
        true => read_rows(path),
        false => Ok(Vec::new()),
    }
}

/// Reads `failures.csv`, or none if it does not exist yet.
pub fn read_failures(path: &Path) -> Result<Vec<FailureRow>, RunnerError> {
    match path.exists() {
        true => read(path, Layout { header: failure_header(), parse: FailureRow::from_fields, previous: None }),
        false => Ok(Vec::new()),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A row with every field set, for tests here and in the data-set report's.
    pub(crate) fn row(shape_id: &str, source: &str, aoa_deg: f64) -> DataRow {
        DataRow {
            shape_id: shape_id.into(),
            source: source.into(),
            layout_version: 1,
            aoa_deg,
            cd: 0.1,
            cl: 0.2,
            cm: 0.0,
            cd_std: 0.0,
            cl_std: 0.0,
            cm_std: 0.0,
            converged: true,
            retried: false,
            iterations: 100,
            iterations_per_try: 300,
            cells: 1000,
            mesh_level: "fine".into(),
            turbulence: "kOmegaSST".into(),
            re: 2.6e5,
            speed: 0.25,
            rho: 1025.0,
            nu: 1.05e-6,
            ref_area: 0.1,
            ref_length: 1.1,
            moment_centre: [0.5, 0.0, 0.0],
            residuals: [Some(1e-5), Some(2e-5), None, Some(3.5e-4), None, None],
            mesh_seconds: 20.0,
            solve_seconds: 40.0,
            openfoam_version: "v1912 (patch 200626)".into(),
            pipeline: Pipeline::Two,
            params: Vec::new(),
        }
    }

    fn write(path: &Path, header: &[String], rows: &[Vec<String>]) {
        let mut w = csv::Writer::from_path(path).unwrap();
        w.write_record(header).unwrap();
        for r in rows {
            w.write_record(r).unwrap();
        }
    }

    #[test]
    fn rows_and_failures_read_back_as_written() {
        let mut design = row("d", "design", 9.0);
        design.params = (0..PARAMS).map(|i| i as f64 * 1e-3 - 0.031).collect();
        design.cm = -0.012_345_678_9;
        let rows = [row("a", "base", -30.0), design];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cfd.csv");
        write(&path, &row_header(), &rows.iter().map(DataRow::to_fields).collect::<Vec<_>>());
        assert_eq!(read_rows(&path).unwrap(), rows);

        let failure = FailureRow {
            shape_id: "s".into(),
            source: "sample".into(),
            aoa_deg: 5.0,
            stage: "mesh".into(),
            reason: "snappyHexMesh, \"quoted\"\nsecond line".into(),
            mesh_level: "fine".into(),
            openfoam_version: String::new(),
        };
        let path = dir.path().join("failures.csv");
        write(&path, &failure_header(), &[failure.to_fields()]);
        let back = read_failures(&path).unwrap();
        assert_eq!(back, [FailureRow { reason: "snappyHexMesh, \"quoted\" second line".into(), ..failure }]);
    }

    #[test]
    fn the_shipped_data_sets_read_and_write_back_byte_for_byte() {
        for set in ["dataset", "dataset-laminar"] {
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models").join(set).join("cfd.csv");
            let rows = read_rows(&path).unwrap();
            assert!(!rows.is_empty());
            let dir = tempfile::tempdir().unwrap();
            let copy = dir.path().join("cfd.csv");
            write(&copy, &row_header(), &rows.iter().map(DataRow::to_fields).collect::<Vec<_>>());
            let original = std::fs::read(&path).unwrap();
            let end = original.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
            assert!(std::fs::read(&copy).unwrap() == original[..end], "{set} does not round-trip");
        }
    }

    #[test]
    fn a_torn_last_row_is_left_out_and_a_garbled_field_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cfd.csv");
        let mut b = row("b", "sample", 0.0);
        b.params = vec![0.375; PARAMS];
        let lines: Vec<String> =
            [row("a", "base", 0.0), b, row("c", "base", 5.0)].iter().map(|r| r.to_fields().join(",")).collect();
        std::fs::write(&path, format!("{}\n{}\n{}\n{}", row_header().join(","), lines[0], lines[1], &lines[2][..40]))
            .unwrap();
        let rows = read_rows(&path).unwrap();
        assert_eq!(rows.iter().map(|r| r.shape_id.as_str()).collect::<Vec<_>>(), ["a", "b"]);
        assert_eq!(rows[1].params[0], 0.375);

        let garbled = lines[1].replacen("0.375", "0.3x75", 1);
        std::fs::write(&path, format!("{}\n{}\n{garbled}\n", row_header().join(","), lines[0])).unwrap();
        let err = read_rows(&path).unwrap_err().to_string();
        assert!(err.contains("row 3: bad design parameter"), "{err}");
        let garbled = lines[0].replacen("true", "yes", 1);
        std::fs::write(&path, format!("{}\n{garbled}\n", row_header().join(","))).unwrap();
        assert!(read_rows(&path).unwrap_err().to_string().contains("row 2: bad converged"));
    }

    #[test]
    fn a_file_of_other_columns_is_refused_with_the_column() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cfd.csv");
        let mut header = row_header();
        header.swap(4, 5);
        std::fs::write(&path, header.join(",") + "\n").unwrap();
        let err = read_rows(&path).unwrap_err().to_string();
        assert!(err.contains("column 5 is \"cl\", this build reads \"cd\""), "{err}");
        std::fs::write(&path, row_header()[..10].join(",") + "\n").unwrap();
        assert!(read_rows(&path).unwrap_err().to_string().contains("column 11 is \"nothing\""));
    }

    #[test]
    fn a_file_from_before_the_pipeline_column_reads_as_pipeline_1_and_upgrades_in_place() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cfd.csv");
        let mut b = row("b", "sample", 5.0);
        b.params = vec![-0.0125; PARAMS];
        let rows = [row("a", "base", 0.0), b].map(|r| DataRow { pipeline: Pipeline::One, ..r });
        // The previous layout: every column but `pipeline`.
        let old = |r: &DataRow| {
            let mut f = r.to_fields();
            f.remove(PREVIOUS_ROW_COLUMNS);
            f
        };
        write(&path, &previous_row_header(), &rows.iter().map(old).collect::<Vec<_>>());
        assert_eq!(read_rows(&path).unwrap(), rows);

        assert!(upgrade_rows(&path).unwrap());
        let want = dir.path().join("want.csv");
        write(&want, &row_header(), &rows.iter().map(DataRow::to_fields).collect::<Vec<_>>());
        assert_eq!(std::fs::read(&path).unwrap(), std::fs::read(&want).unwrap());
        assert!(!upgrade_rows(&path).unwrap(), "today's layout is left alone");
        assert!(!upgrade_rows(&dir.path().join("absent.csv")).unwrap());

        let mut unknown = rows[0].to_fields();
        unknown[PREVIOUS_ROW_COLUMNS] = "7".into();
        write(&path, &row_header(), &[unknown]);
        assert!(read_rows(&path).unwrap_err().to_string().contains("row 2: bad pipeline"));
    }
}
