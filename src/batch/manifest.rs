//! The batch manifest (TOML): parts, grippers, jobs and grid settings. Its format is
//! documented in the README; `assets/batch.toml` is an example.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::Job;
use crate::error::{Error, Result};
use crate::model::{GridAxes, Gripper, Origin, Part, Stroke};

use crate::eval::BackendChoice;
use crate::output::Outputs;
use crate::pipeline;

/// The kinds of job a manifest can ask for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobKind {
    Surface,
    Analyze,
    Adjust,
    /// analyze with the rigid-body check (`formcage verify`).
    Verify,
}

impl JobKind {
    pub fn name(&self) -> &'static str {
        match self {
            JobKind::Surface => "surface",
            JobKind::Analyze => "analyze",
            JobKind::Adjust => "adjust",
            JobKind::Verify => "verify",
        }
    }

    pub fn parse(s: &str) -> Result<JobKind> {
        match s {
            "surface" => Ok(JobKind::Surface),
            "analyze" => Ok(JobKind::Analyze),
            "adjust" => Ok(JobKind::Adjust),
            "verify" => Ok(JobKind::Verify),
            _ => Err(Error::Invalid(format!(
                "unknown job '{s}' (surface, analyze, adjust, verify)"
            ))),
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct GridSpec {
    nx: Option<usize>,
    ntheta: Option<usize>,
    /// [MIN, MAX]; default: per part and gripper, wide enough to reach escape.
    x_range: Option<[f64; 2]>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct PartEntry {
    file: String,
    name: Option<String>,
    /// Restrict this part to these grippers (default: all).
    grippers: Option<Vec<String>>,
    /// How a drawing is read (as the CLI's --layer, --loop, --chord-tol, --units).
    layer: Option<String>,
    #[serde(rename = "loop")]
    loop_choice: Option<String>,
    chord_tol: Option<f64>,
    units: Option<String>,
    /// "all": every outer loop of the drawing is a part of its own, named
    /// `NAME-LABEL` (LABEL: the loop's layer, handle or number).
    loops: Option<String>,
}

impl PartEntry {
    fn drawing(&self) -> Result<crate::model::cad::ImportOptions> {
        crate::jobs::drawing_options(
            self.layer.clone(),
            self.loop_choice.as_deref(),
            self.chord_tol,
            self.units.clone(),
        )
    }

    fn all_loops(&self) -> bool {
        self.loops.as_deref() == Some("all")
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct GripperEntry {
    name: String,
    file: Option<String>,
    fingers: Option<[f64; 4]>,
    finger_radius: Option<f64>,
    stroke: Option<Vec<Option<f64>>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestFile {
    out: Option<String>,
    jobs: Option<Vec<String>>,
    /// The files of each surface job: ["npy", "json"] leaves out the heightmap PNGs
    /// (default: all). Analyze and adjust jobs write their pictures regardless.
    outputs: Option<Vec<String>>,
    backend: Option<String>,
    grid: Option<GridSpec>,
    #[serde(default)]
    parts: Vec<PartEntry>,
    #[serde(default)]
    grippers: Vec<GripperEntry>,
}

/// A parsed manifest; paths in it are relative to its own folder.
#[derive(Debug, Clone)]
pub struct Manifest {
    pub path: PathBuf,
    pub out: PathBuf,
    file: ManifestFile,
    kinds: Vec<JobKind>,
    backend: BackendChoice,
    outputs: Outputs,
}

fn safe_name(s: &str) -> bool {
    !s.is_empty()
        && s != "."
        && s != ".."
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))
}

impl Manifest {
    pub fn load(path: &Path) -> Result<Manifest> {
        let text = crate::input::read_text(path)?;
        let bad = |message: String| Error::Format {
            path: path.to_path_buf(),
            message,
        };
        if text.trim().is_empty() {
            return Err(bad("the manifest is empty".into()));
        }
        let file: ManifestFile =
            toml::from_str(&text).map_err(|e| bad(format!("not a manifest: {e}")))?;
        if file.parts.is_empty() {
            return Err(bad("no [[parts]]".into()));
        }
        if file.grippers.is_empty() {
            return Err(bad("no [[grippers]]".into()));
        }
        let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        let out = base.join(file.out.as_deref().unwrap_or("batch-out"));
        let kinds = file
            .jobs
            .clone()
            .unwrap_or_else(|| vec!["surface".into()])
            .iter()
            .map(|k| JobKind::parse(k))
            .collect::<Result<Vec<_>>>()
            .map_err(|e| bad(e.to_string()))?;
        let backend: BackendChoice = file
            .backend
            .as_deref()
            .unwrap_or("auto")
            .parse()
            .map_err(|e: Error| bad(e.to_string()))?;
        let outputs = match &file.outputs {
            Some(list) => Outputs::from_names(list).map_err(|e| bad(e.to_string()))?,
            None => Outputs::ALL,
        };
        let mut seen = std::collections::HashSet::new();
        for g in &file.grippers {
            if !safe_name(&g.name) {
                return Err(bad(format!(
                    "gripper name '{}' must be letters, digits, '_', '-', '.'",
                    g.name
                )));
            }
            if !seen.insert(g.name.clone()) {
                return Err(bad(format!("gripper name '{}' appears twice", g.name)));
            }
            let inline = g.fingers.is_some() || g.finger_radius.is_some() || g.stroke.is_some();
            match (&g.file, inline) {
                (None, _) if g.fingers.is_none() => {
                    return Err(bad(format!("gripper '{}' needs a file or fingers", g.name)))
                }
                // Both would be resolved silently one way or the other: say which.
                (Some(f), true) => {
                    return Err(bad(format!(
                        "gripper '{}' gives both file = \"{f}\" and inline values; give one",
                        g.name
                    )))
                }
                _ => {}
            }
        }
        check_parts(&file.parts, &seen).map_err(bad)?;
        Ok(Manifest {
            path: path.to_path_buf(),
            out,
            file,
            kinds,
            backend,
            outputs,
        })
    }

    /// The backend the manifest asks for (`backend = "auto"` by default): the caller
    /// opens one evaluator from it for the whole run.
    pub fn backend(&self) -> BackendChoice {
        self.backend
    }

    fn base(&self) -> PathBuf {
        self.path.parent().unwrap_or(Path::new(".")).to_path_buf()
    }

    /// Every job in canonical order (parts, then grippers, then job kinds, as listed):
    /// the order shards slice.
    pub fn jobs(&self) -> Result<Vec<Job>> {
        let base = self.base();
        let mut jobs = Vec::new();
        let entries = self.parts(&base)?;
        let names = crate::output::names::unique_components(entries.iter().map(|e| e.1.as_str()));
        for ((p, _, part_bytes, part, how), pname) in entries.iter().zip(names) {
            for g in &self.file.grippers {
                if p.grippers
                    .as_ref()
                    .is_some_and(|list| !list.contains(&g.name))
                {
                    continue;
                }
                let (gripper, gripper_src) = self.gripper(g, &base);
                for &kind in &self.kinds {
                    let mut h = Fnv::default();
                    h.write(b"formcage-batch-v1");
                    // A new version may compute other results from the same inputs: an
                    // upgrade re-runs every job.
                    h.write(env!("CARGO_PKG_VERSION").as_bytes());
                    h.write(part_bytes);
                    if !how.is_empty() {
                        h.write(how.as_bytes());
                    }
                    h.write(gripper_src.as_bytes());
                    h.write(
                        format!(
                            "{:?}",
                            self.file.grid.as_ref().map(|g| (g.nx, g.ntheta, g.x_range))
                        )
                        .as_bytes(),
                    );
                    h.write(kind.name().as_bytes());
                    // Only a non-default list enters the hash, so the jobs of manifests
                    // without `outputs` keep their hashes; a changed list re-runs them.
                    if kind == JobKind::Surface && self.outputs != Outputs::ALL {
                        h.write(self.outputs.names().join(",").as_bytes());
                    }
                    let inputs = match (&part, &gripper) {
                        (Ok(p), Ok(g)) => self
                            .axes(p, g)
                            .map(|a| (p.clone(), g.clone(), a))
                            .map_err(|e| e.to_string()),
                        (Err(e), _) => Err(e.clone()),
                        (_, Err(e)) => Err(e.clone()),
                    };
                    jobs.push(Job {
                        part_name: pname.clone(),
                        gripper_name: g.name.clone(),
                        kind,
                        inputs,
                        dir: self.out.join(&pname).join(&g.name).join(kind.name()),
                        input_hash: format!("{:016x}", h.0),
                        outputs: self.outputs,
                    });
                }
            }
        }
        Ok(jobs)
    }

    /// The parts of the manifest, each entry read once: a drawing with `loops = "all"`
    /// gives one part per outer loop.
    fn parts(&self, base: &Path) -> Result<Vec<Entry<'_>>> {
        let mut entries: Vec<Entry> = Vec::new();
        for p in &self.file.parts {
            let ppath = base.join(&p.file);
            let drawing = p.drawing()?;
            // Read through the limited reader (a FIFO, a device or a huge file is refused
            // before anything is read), for the hash and then the part.
            let bytes = match crate::input::read_bytes(&ppath, crate::input::MAX_TEXT_BYTES) {
                Ok(b) => b,
                Err(e) => {
                    entries.push((
                        p,
                        part_name(p),
                        Vec::new(),
                        Err(e.to_string()),
                        String::new(),
                    ));
                    continue;
                }
            };
            // Only options that are given enter the hash, so that the jobs of entries
            // without them keep their hashes.
            let how = if drawing == Default::default() && p.loops.is_none() {
                String::new()
            } else {
                format!("{:?}{:?}", drawing, p.loops)
            };
            if !p.all_loops() {
                let part = crate::jobs::load_part(&ppath, Origin::Centroid, &drawing)
                    .map(|(part, _)| part)
                    .map_err(|e| e.to_string());
                entries.push((p, part_name(p), bytes, part, how));
                continue;
            }
            match crate::jobs::load_parts_all(&ppath, Origin::Centroid, &drawing) {
                Ok(parts) => {
                    let stem = stem_of(&p.file);
                    for (part, _) in parts {
                        // The loop's label after the file's stem, under the entry's name.
                        let suffix = part.name().strip_prefix(stem.as_str()).unwrap_or("");
                        let name = format!("{}{suffix}", part_name(p));
                        let how = format!("{how}{name}");
                        entries.push((p, name, bytes.clone(), Ok(part), how));
                    }
                }
                Err(e) => entries.push((p, part_name(p), bytes, Err(e.to_string()), how)),
            }
        }
        Ok(entries)
    }

    fn axes(&self, part: &Part, gripper: &Gripper) -> Result<GridAxes> {
        let inputs = crate::jobs::Inputs::new(part.clone(), gripper.clone())?;
        let spec = self.file.grid.clone().unwrap_or(GridSpec {
            nx: None,
            ntheta: None,
            x_range: None,
        });
        let (nx, nt) = pipeline::COARSE_GRID;
        let job = inputs.on_grid(
            spec.x_range.map(|[a, b]| (a, b)),
            spec.nx.unwrap_or(nx),
            spec.ntheta.unwrap_or(nt),
        )?;
        Ok(job.axes)
    }

    /// The gripper of an entry, and the text its result depends on (for the hash).
    fn gripper(
        &self,
        g: &GripperEntry,
        base: &Path,
    ) -> (std::result::Result<Gripper, String>, String) {
        let src = format!("{:?}{:?}{:?}", g.fingers, g.finger_radius, g.stroke);
        // `load` refused entries with both a file and inline values.
        match &g.file {
            Some(f) => {
                let p = base.join(f);
                match crate::input::read_text(&p) {
                    Ok(text) => {
                        let spec = crate::jobs::GripperSpec {
                            file: Some(p),
                            ..Default::default()
                        };
                        let made = spec.resolve(MISSING_GRIPPER).map_err(|e| e.to_string());
                        (made, src + &text)
                    }
                    Err(e) => (Err(e.to_string()), src),
                }
            }
            None => {
                if g.fingers.is_none() {
                    return (Err(format!("gripper '{}': {MISSING_GRIPPER}", g.name)), src);
                }
                let made = g
                    .stroke
                    .as_deref()
                    .map(Stroke::from_list)
                    .transpose()
                    .and_then(|stroke| {
                        crate::jobs::GripperSpec {
                            file: None,
                            fingers: g.fingers,
                            finger_radius: g.finger_radius,
                            stroke,
                        }
                        .resolve(MISSING_GRIPPER)
                    })
                    .map_err(|e| format!("gripper '{}': {e}", g.name));
                (made, src)
            }
        }
    }
}

/// The parts' names (safe, distinct), their grippers (among `grippers`) and how their
/// drawings are read.
fn check_parts(
    parts: &[PartEntry],
    grippers: &std::collections::HashSet<String>,
) -> std::result::Result<(), String> {
    let mut seen = std::collections::HashSet::new();
    for p in parts {
        let name = part_name(p);
        if !safe_name(&name) {
            return Err(format!(
                "part name '{name}' must be letters, digits, '_', '-', '.'"
            ));
        }
        if !seen.insert(name.clone()) {
            return Err(format!("part name '{name}' appears twice"));
        }
        for g in p.grippers.iter().flatten() {
            if !grippers.contains(g) {
                return Err(format!("part '{name}' names unknown gripper '{g}'"));
            }
        }
        if let Some(l) = p.loops.as_deref().filter(|&l| l != "all") {
            return Err(format!(
                "part '{name}': loops = \"{l}\"; the one value is \"all\" (one loop: loop = \"largest\", a number or a handle)"
            ));
        }
        if p.all_loops() && p.loop_choice.is_some() {
            return Err(format!(
                "part '{name}' gives both loops = \"all\" and loop; give one"
            ));
        }
        p.drawing()
            .map_err(|e| format!("part '{name}': loop: {e}"))?;
    }
    Ok(())
}

/// A part of the run: its entry, name, file bytes, the part (or why not), and how it
/// was read (empty for the defaults, so that such jobs keep their hashes).
type Entry<'m> = (
    &'m PartEntry,
    String,
    Vec<u8>,
    std::result::Result<Part, String>,
    String,
);

/// How a manifest gives a gripper.
const MISSING_GRIPPER: &str = "give file = \"GRIPPER.toml\" or fingers = [F1, F2, F3, F4]";

fn part_name(p: &PartEntry) -> String {
    p.name.clone().unwrap_or_else(|| stem_of(&p.file))
}

fn stem_of(file: &str) -> String {
    Path::new(file)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "part".into())
}

/// FNV-1a, 64 bit: a stable hash of a job's inputs (std's hasher is not stable across
/// releases, and resume must survive an upgrade of the toolchain).
#[derive(Default)]
struct Fnv(u64);

impl Fnv {
    fn write(&mut self, b: &[u8]) {
        if self.0 == 0 {
            self.0 = 0xcbf29ce484222325;
        }
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x100000001b3);
        }
        // Separate fields so ("ab", "c") and ("a", "bc") differ.
        self.0 ^= 0xff;
        self.0 = self.0.wrapping_mul(0x100000001b3);
    }
}
