//! The library's module graph, drawn from the `crate::` and `super::` paths in the code of
//! every file of src/ (the binary in src/bin/ apart; comments and string literals are not
//! code). Its nodes are the top-level modules and, inside `analysis`, each submodule
//! (`analysis` itself is the facade `analysis/mod.rs` and its re-exports). The graph has no
//! cycle and no import points up a layer of [`LAYERS`]; the root's re-exports (`Error`,
//! `Result`, `Part`, ...) count as imports of the module that defines them.
//! docs/architecture.md section 2 states the same layers (checked here too). Inside
//! `model::cad` the files' own graph has no cycle either ([`cad_graph`]).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, from the bottom. A module imports only modules of its own layer or of layers
/// below it (and, by the cycle check, no two modules import each other round a loop).
const LAYERS: &[&[&str]] = &[
    &["error", "geometry", "memory", "rng"],
    &["cancel", "input"],
    &["model"],
    &["eval"],
    &[
        "analysis::basins",
        "analysis::closure",
        "analysis::edge_tree",
        "analysis::no_basin",
    ],
    &["analysis::exact"],
    &["analysis::lower_bounds", "analysis::corner_solve"],
    &["analysis::refine"],
    &["analysis::quasi_static", "analysis::tolerance"],
    &[
        "analysis::schema",
        "analysis::minima_groups",
        "analysis::summary",
    ],
    &["analysis::funnel_check"],
    &["analysis", "analysis::report"],
    &["output"],
    &["verify"],
    &["pipeline"],
    &["bench", "design", "plan"],
    &["jobs"],
    &["batch"],
];

/// An import edge's places: "file:line" of each path that makes it.
type Graph = BTreeMap<String, BTreeMap<String, BTreeSet<String>>>;

fn src_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n != "bin") {
                rust_files(&p, out);
            }
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The text with comments and the contents of string and char literals blanked (newlines
/// kept, so line numbers stay), leaving code only.
fn code_only(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let blank = |out: &mut String, ch: char| out.push(if ch == '\n' { '\n' } else { ' ' });
    let mut i = 0;
    while i < c.len() {
        let at = |k: usize| c.get(i + k).copied().unwrap_or('\0');
        if at(0) == '/' && at(1) == '/' {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if at(0) == '/' && at(1) == '*' {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    blank(&mut out, c[i]);
                    i += 1;
                }
            }
        } else if at(0) == 'r'
            && (at(1) == '"' || at(1) == '#')
            && !(i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_'))
        {
            // A raw string r#"..."#: the number of hashes closes it.
            let mut k = i + 1;
            while c.get(k) == Some(&'#') {
                k += 1;
            }
            if c.get(k) != Some(&'"') {
                out.push(c[i]);
                i += 1;
                continue;
            }
            let hashes = k - i - 1;
            i = k + 1;
            out.push_str("\"\"");
            while i < c.len() {
                if c[i] == '"' && (0..hashes).all(|h| c.get(i + 1 + h) == Some(&'#')) {
                    i += 1 + hashes;
                    break;
                }
                blank(&mut out, c[i]);
                i += 1;
            }
        } else if at(0) == '"' {
            i += 1;
            out.push_str("\"\"");
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' {
                    blank(&mut out, c[i]);
                    i += 1;
                }
                if i < c.len() {
                    blank(&mut out, c[i]);
                    i += 1;
                }
            }
            i += 1;
        } else if at(0) == '\'' && (at(1) == '\\' || at(2) == '\'') {
            // A char literal ('{', '\n', '\''), not a lifetime.
            let end = if at(1) == '\\' {
                (i + 3..c.len()).find(|&k| c[k] == '\'').unwrap_or(c.len())
            } else {
                i + 2
            };
            out.push_str("' '");
            i = end + 1;
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

fn is_ident(ch: char) -> bool {
    ch.is_alphanumeric() || ch == '_'
}

/// The paths of one `use` tree (or plain path) starting at `c[*i]`: `a::b::{c, d::{e}, self}`
/// gives `a::b::c`, `a::b::d::e`, `a::b` (each as segments).
fn path_tree(c: &[char], i: &mut usize, prefix: Vec<String>, out: &mut Vec<Vec<String>>) {
    let mut segs = prefix;
    loop {
        while *i < c.len() && c[*i].is_whitespace() {
            *i += 1;
        }
        if *i < c.len() && c[*i] == '{' {
            *i += 1;
            loop {
                path_tree(c, i, segs.clone(), out);
                while *i < c.len() && c[*i].is_whitespace() {
                    *i += 1;
                }
                match c.get(*i) {
                    Some(',') => *i += 1,
                    Some('}') => {
                        *i += 1;
                        return;
                    }
                    _ => return,
                }
                while *i < c.len() && c[*i].is_whitespace() {
                    *i += 1;
                }
                if c.get(*i) == Some(&'}') {
                    *i += 1;
                    return;
                }
            }
        }
        let start = *i;
        while *i < c.len() && (is_ident(c[*i]) || c[*i] == '*') {
            *i += 1;
        }
        let seg: String = c[start..*i].iter().collect();
        if seg.is_empty() || seg == "*" {
            out.push(segs);
            return;
        }
        if seg != "self" {
            segs.push(seg);
        }
        if c.get(*i) == Some(&':') && c.get(*i + 1) == Some(&':') {
            *i += 2;
        } else {
            // `x as y`, a call, a type's end: the path ends here.
            out.push(segs);
            return;
        }
    }
}

/// Every absolute path named by `crate::` or `super::` in `code` of the file whose module
/// is `module`, with its line. Inline modules (`mod tests { ... }`) move `super::` down.
fn paths_in(code: &str, module: &[String]) -> Vec<(Vec<String>, usize)> {
    let c: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    // Inline modules open: their name and the brace depth inside them.
    let mut inline: Vec<(String, usize)> = Vec::new();
    let mut depth = 0usize;
    let mut line = 1;
    let mut i = 0;
    let word_at = |i: usize, w: &str| {
        c[i..].iter().take(w.len()).copied().eq(w.chars())
            && !(i > 0 && is_ident(c[i - 1]))
            && !c.get(i + w.len()).is_some_and(|&ch| is_ident(ch))
    };
    while i < c.len() {
        match c[i] {
            '\n' => line += 1,
            '{' => depth += 1,
            '}' => {
                if inline.last().is_some_and(|&(_, d)| d == depth) {
                    inline.pop();
                }
                depth = depth.saturating_sub(1);
            }
            _ => {}
        }
        if word_at(i, "mod") {
            let mut k = i + 3;
            while k < c.len() && c[k].is_whitespace() {
                k += 1;
            }
            let s = k;
            while k < c.len() && is_ident(c[k]) {
                k += 1;
            }
            let name: String = c[s..k].iter().collect();
            while k < c.len() && c[k].is_whitespace() {
                k += 1;
            }
            if !name.is_empty() && c.get(k) == Some(&'{') {
                inline.push((name, depth + 1));
            }
        }
        let crate_path = word_at(i, "crate") || (c[i] == '$' && word_at(i + 1, "crate"));
        if (crate_path || word_at(i, "super")) && !(i > 1 && c[i - 1] == ':' && c[i - 2] == ':') {
            let mut here: Vec<String> = module.to_vec();
            here.extend(inline.iter().map(|(n, _)| n.clone()));
            let mut k = i + usize::from(c[i] == '$');
            let mut base = if crate_path { Vec::new() } else { here };
            if crate_path {
                k += 5;
            } else {
                while word_at(k, "super") {
                    base.pop();
                    k += 5;
                    if c.get(k) == Some(&':') && c.get(k + 1) == Some(&':') {
                        k += 2;
                    }
                }
                k -= 2;
            }
            if c.get(k) == Some(&':') && c.get(k + 1) == Some(&':') {
                k += 2;
                let mut found = Vec::new();
                path_tree(&c, &mut k, base, &mut found);
                out.extend(found.into_iter().map(|p| (p, line)));
            }
        }
        i += 1;
    }
    out
}

/// The module path of a file under src/ (`analysis/refine/mod.rs`: analysis::refine).
fn module_of(rel: &Path) -> Vec<String> {
    let mut segs: Vec<String> = rel
        .with_extension("")
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if segs.last().is_some_and(|s| s == "mod" || s == "lib") {
        segs.pop();
    }
    segs
}

/// What the graph's nodes are made of: the modules declared in lib.rs and analysis/mod.rs,
/// and the names those two files re-export, with what they re-export.
struct Names {
    top: BTreeSet<String>,
    analysis: BTreeSet<String>,
    root_uses: BTreeMap<String, Vec<String>>,
    analysis_uses: BTreeMap<String, Vec<String>>,
}

fn declared_modules(code: &str) -> BTreeSet<String> {
    code.lines()
        .filter_map(|l| {
            let l = l.trim();
            let l = l
                .strip_prefix("pub ")
                .or(l.strip_prefix("pub(crate) "))
                .unwrap_or(l);
            l.strip_prefix("mod ")?
                .strip_suffix(';')
                .map(str::to_string)
        })
        .collect()
}

/// `pub use a::{B, C};` in `code` (of module `module`): B -> module::a::B, ...
fn re_exports(code: &str, module: &[String]) -> BTreeMap<String, Vec<String>> {
    let c: Vec<char> = code.chars().collect();
    let mut out = BTreeMap::new();
    for (at, _) in code.match_indices("pub use ") {
        let mut k = code[..at].chars().count() + 8;
        let mut found = Vec::new();
        path_tree(&c, &mut k, Vec::new(), &mut found);
        for p in found {
            let mut abs = module.to_vec();
            if p.first().is_some_and(|s| s == "crate") {
                abs.clear();
                abs.extend(p[1..].iter().cloned());
            } else {
                abs.extend(p.iter().cloned());
            }
            if let Some(last) = p.last() {
                out.insert(last.clone(), abs);
            }
        }
    }
    out
}

fn names() -> Names {
    let src = src_dir();
    let lib = code_only(&std::fs::read_to_string(src.join("lib.rs")).unwrap());
    let am = code_only(&std::fs::read_to_string(src.join("analysis/mod.rs")).unwrap());
    let analysis = vec!["analysis".to_string()];
    Names {
        top: declared_modules(&lib),
        analysis: declared_modules(&am),
        root_uses: re_exports(&lib, &[]),
        analysis_uses: re_exports(&am, &analysis),
    }
}

/// The node an absolute path lands in; None for the root itself. Panics on a path the
/// crate does not declare (so the parse cannot lose an edge quietly).
fn node_of(path: &[String], n: &Names) -> Option<String> {
    let first = path.first()?;
    if let Some(target) = n.root_uses.get(first) {
        return node_of(target, n);
    }
    assert!(
        n.top.contains(first),
        "crate::{} names no module",
        path.join("::")
    );
    if first != "analysis" {
        return Some(first.clone());
    }
    let Some(second) = path.get(1) else {
        return Some("analysis".into());
    };
    if n.analysis.contains(second) {
        return Some(format!("analysis::{second}"));
    }
    match n.analysis_uses.get(second) {
        Some(target) => node_of(target, n),
        // A name of the facade's own (none today): the facade.
        None => Some("analysis".into()),
    }
}

/// Node -> the nodes it imports, with the places that import them.
fn graph() -> Graph {
    let src = src_dir();
    let n = names();
    let mut files = vec![];
    rust_files(&src, &mut files);
    let mut g = Graph::new();
    for f in files {
        let rel = f.strip_prefix(&src).unwrap();
        let module = module_of(rel);
        let from = if module.is_empty() {
            continue;
        } else {
            node_of(&module, &n).unwrap()
        };
        let code = code_only(&std::fs::read_to_string(&f).unwrap());
        let deps = g.entry(from.clone()).or_default();
        // analysis/mod.rs re-exports: its imports are those of its `pub use` lines too.
        for (path, line) in paths_in(&code, &module) {
            if let Some(to) = node_of(&path, &n) {
                if to != from {
                    let place = format!("{}:{line}", rel.display());
                    deps.entry(to).or_default().insert(place);
                }
            }
        }
        if from == "analysis" {
            for target in n.analysis_uses.values() {
                if let Some(to) = node_of(target, &n) {
                    if to != from {
                        deps.entry(to)
                            .or_default()
                            .insert("analysis/mod.rs (pub use)".into());
                    }
                }
            }
        }
    }
    g
}

/// A cycle through `start`, if any (depth-first search over nodes after `start`).
fn cycle_from(g: &Graph, start: &str, path: &mut Vec<String>) -> Option<Vec<String>> {
    for next in g
        .get(path.last().unwrap())
        .into_iter()
        .flat_map(|d| d.keys())
    {
        if next == start {
            let mut c = path.clone();
            c.push(next.clone());
            return Some(c);
        }
        if !path.contains(next) && next.as_str() > start {
            path.push(next.clone());
            if let Some(c) = cycle_from(g, start, path) {
                return Some(c);
            }
            path.pop();
        }
    }
    None
}

fn cycles(g: &Graph) -> Vec<String> {
    g.keys()
        .filter_map(|m| cycle_from(g, m, &mut vec![m.clone()]))
        .map(|c| c.join(" -> "))
        .collect()
}

fn layer_of(node: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&node))
}

/// Every import that points up a layer, or from or to a node no layer holds.
fn up_imports(g: &Graph) -> Vec<String> {
    let mut bad = Vec::new();
    for (from, deps) in g {
        for (to, places) in deps {
            let ok = match (layer_of(from), layer_of(to)) {
                (Some(a), Some(b)) => b <= a,
                _ => false,
            };
            if !ok {
                let (a, b) = (layer_of(from), layer_of(to));
                bad.push(format!(
                    "{from} (layer {a:?}) -> {to} (layer {b:?}) at {places:?}"
                ));
            }
        }
    }
    bad
}

#[test]
fn the_module_graph_has_no_cycle() {
    let g = graph();
    assert!(
        g.contains_key("analysis::refine") && g.contains_key("verify"),
        "{g:?}"
    );
    let c = cycles(&g);
    assert!(c.is_empty(), "cycles: {c:#?}");
}

#[test]
fn no_import_points_up_a_layer() {
    let g = graph();
    let bad = up_imports(&g);
    assert!(bad.is_empty(), "imports up a layer: {bad:#?}");
    // Every layer's name is a module of the crate (a renamed module is renamed here).
    let nodes: BTreeSet<&String> = g.keys().chain(g.values().flat_map(|d| d.keys())).collect();
    for name in LAYERS.iter().flat_map(|l| l.iter()) {
        assert!(
            nodes.contains(&name.to_string()),
            "{name} is in LAYERS but not in src/"
        );
    }
}

/// docs/architecture.md's layer table (rows `| N | `module`, ... |`) lists the same layers.
#[test]
fn the_architecture_page_states_these_layers() {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/architecture.md"))
            .unwrap();
    let mut layers: BTreeMap<usize, BTreeSet<String>> = BTreeMap::new();
    for row in doc.lines() {
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        let (Some(num), Some(mods)) = (cells.get(1), cells.get(2)) else {
            continue;
        };
        let Ok(num) = num.parse::<usize>() else {
            continue;
        };
        let names = mods.split('`').skip(1).step_by(2).map(str::to_string);
        layers.entry(num).or_default().extend(names);
    }
    let doc_layers: Vec<BTreeSet<String>> = layers.into_values().collect();
    let ours: Vec<BTreeSet<String>> = LAYERS
        .iter()
        .map(|l| l.iter().map(|s| s.to_string()).collect())
        .collect();
    assert_eq!(
        doc_layers, ours,
        "docs/architecture.md section 2 and LAYERS differ"
    );
}

/// The checks can fail: an injected cycle and an injected import up a layer are found.
#[test]
fn an_injected_cycle_or_up_import_is_found() {
    let mut g = graph();
    assert!(cycles(&g).is_empty());
    g.entry("model".into())
        .or_default()
        .entry("verify".into())
        .or_default();
    assert!(
        !cycles(&g).is_empty(),
        "model -> verify closes a loop through verify -> model"
    );
    assert!(up_imports(&g).iter().any(|b| b.starts_with("model (layer")));
    let mut g = graph();
    g.entry("analysis::exact".into())
        .or_default()
        .entry("analysis::refine".into())
        .or_default();
    assert!(!cycles(&g).is_empty());
}

/// The parse: use trees, `super::` from a file and from an inline module, re-exports, and
/// paths inside comments and strings ignored.
#[test]
fn paths_are_read_as_the_compiler_reads_them() {
    let n = names();
    let code = code_only(
        "use crate::analysis::{exact::ExactEvaluator, refine::{self, Bottom}, Report};\n\
         use super::closure; // crate::batch\n\
         let s = \"crate::jobs\"; let c = '{';\n\
         mod tests { use super::*; use super::super::lower_bounds; }\n\
         fn f() -> crate::Result<()> { crate::model::Part::x() }\n",
    );
    let module: Vec<String> = vec!["analysis".into(), "corner_solve".into()];
    let got: BTreeSet<String> = paths_in(&code, &module)
        .into_iter()
        .filter_map(|(p, _)| node_of(&p, &n))
        .collect();
    let want: BTreeSet<String> = [
        "analysis::exact",
        "analysis::refine",
        "analysis::report",
        "analysis::closure",
        "analysis::corner_solve",
        "analysis::lower_bounds",
        "error",
        "model",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    assert_eq!(got, want);
}

/// The graph of the files of `model::cad`, drawn from their `super::` and `crate::` paths
/// that land in `model::cad`: a node per file, `cad` for the facade (mod.rs, which declares
/// and uses every file; a name it re-exports counts as its defining file's).
fn cad_graph() -> Graph {
    let dir = src_dir().join("model/cad");
    let code_of = |f: &str| code_only(&std::fs::read_to_string(dir.join(f)).unwrap());
    let facade = code_of("mod.rs");
    let files = declared_modules(&facade);
    let cad = vec!["model".to_string(), "cad".to_string()];
    let uses = re_exports(&facade, &cad);
    let node = |p: &[String]| -> Option<String> {
        if p.len() < 3 || p[0] != "model" || p[1] != "cad" {
            return None;
        }
        if files.contains(&p[2]) {
            return Some(p[2].clone());
        }
        match uses.get(&p[2]) {
            Some(t) if t.len() >= 3 && files.contains(&t[2]) => Some(t[2].clone()),
            _ => Some("cad".into()),
        }
    };
    let mut g = Graph::new();
    for f in &files {
        g.entry("cad".into())
            .or_default()
            .entry(f.clone())
            .or_default()
            .insert("model/cad/mod.rs".into());
    }
    for f in &files {
        let file = format!("{f}.rs");
        let mut module = cad.clone();
        module.push(f.clone());
        let deps = g.entry(f.clone()).or_default();
        for (path, line) in paths_in(&code_of(&file), &module) {
            if let Some(to) = node(&path) {
                if &to != f {
                    let place = format!("model/cad/{file}:{line}");
                    deps.entry(to).or_default().insert(place);
                }
            }
        }
    }
    g
}

/// Inside `model::cad` too the imports form no loop: no file imports the facade, and no
/// two files import each other round a loop.
#[test]
fn model_cad_files_have_no_cycle() {
    let mut g = cad_graph();
    assert!(
        g.get("dxf").is_some_and(|d| d.contains_key("dxf_walk")),
        "{g:?}"
    );
    let c = cycles(&g);
    assert!(c.is_empty(), "cycles inside model::cad: {c:#?}");
    // The check can fail: a file importing the facade closes a loop.
    g.entry("flatten".into())
        .or_default()
        .entry("cad".into())
        .or_default();
    assert!(!cycles(&g).is_empty());
}
