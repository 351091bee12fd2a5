//! The batch summary: summary.csv, summary.json and index.html (a gallery of every picture
//! with its key numbers), gathered from the done.json of every complete job, so that after
//! all shards have run, any run writes the summary of the whole manifest.

use std::fmt::Write as _;

use super::{Job, JobRecord, Manifest, DONE, FAILED};
use crate::error::Result;
use crate::output::write_atomic;

fn read_record(job: &Job, name: &str) -> Option<JobRecord> {
    let t = std::fs::read_to_string(job.dir.join(name)).ok()?;
    serde_json::from_str(&t).ok()
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Writes summary.csv, summary.json and index.html into the manifest's output folder.
pub fn write(manifest: &Manifest, jobs: &[Job]) -> Result<()> {
    std::fs::create_dir_all(&manifest.out).map_err(|error| crate::Error::Io {
        path: manifest.out.clone(),
        error,
    })?;
    let mut rows: Vec<(String, Option<JobRecord>)> = Vec::new();
    for job in jobs {
        let rec = read_record(job, DONE)
            .filter(|r| r.input_hash == job.input_hash)
            .or_else(|| read_record(job, FAILED).filter(|r| r.input_hash == job.input_hash));
        rows.push((job.key(), rec));
    }
    // Every number any job reported becomes a column.
    let mut cols: Vec<String> = Vec::new();
    for (_, r) in &rows {
        for k in r.iter().flat_map(|r| r.numbers.keys()) {
            if !cols.contains(k) {
                cols.push(k.clone());
            }
        }
    }
    let csv = summary_csv(jobs, &rows, &cols);
    let json: Vec<serde_json::Value> = jobs
        .iter()
        .zip(&rows)
        .map(|(job, (key, r))| match r {
            Some(r) => serde_json::to_value(r).unwrap_or_default(),
            None => serde_json::json!({"key": key, "part": job.part_name, "gripper": job.gripper_name, "job": job.kind.name(), "status": "pending"}),
        })
        .collect();
    let counts = |s: &str| {
        rows.iter()
            .filter(|(_, r)| r.as_ref().map(|r| r.status.as_str()) == Some(s))
            .count()
    };
    let (done, failed) = (counts("done"), counts("failed"));
    let pending = rows.len() - done - failed;

    let html = index_html(manifest, jobs, &rows, (done, failed, pending));

    let out = &manifest.out;
    write_atomic(&out.join("summary.csv"), |w| w.write_all(csv.as_bytes()))?;
    write_atomic(&out.join("summary.json"), |w| {
        serde_json::to_writer_pretty(
            &mut *w,
            &serde_json::json!({"jobs": json, "done": done, "failed": failed, "pending": pending}),
        )
        .map_err(std::io::Error::other)
    })?;
    write_atomic(&out.join("index.html"), |w| w.write_all(html.as_bytes()))?;
    Ok(())
}

/// A number of a job's record as a table cell: a string as it is, anything else as JSON.
fn num(v: Option<&serde_json::Value>) -> String {
    match v {
        Some(serde_json::Value::String(s)) => s.clone(),
        Some(v) => v.to_string(),
        None => String::new(),
    }
}

/// summary.csv: a row per job, a column per number any job reported.
fn summary_csv(jobs: &[Job], rows: &[(String, Option<JobRecord>)], cols: &[String]) -> String {
    let mut csv = String::from("part,gripper,job,status,seconds");
    for c in cols {
        csv.push(',');
        csv.push_str(&csv_field(c));
    }
    csv.push_str(",error\n");
    for (job, (_, r)) in jobs.iter().zip(rows) {
        let (status, secs) = r
            .as_ref()
            .map(|r| (r.status.as_str(), format!("{:.3}", r.seconds)))
            .unwrap_or(("pending", String::new()));
        let _ = write!(
            csv,
            "{},{},{},{status},{secs}",
            csv_field(&job.part_name),
            csv_field(&job.gripper_name),
            job.kind.name()
        );
        for c in cols {
            csv.push(',');
            csv.push_str(&csv_field(&num(r.as_ref().and_then(|r| r.numbers.get(c)))));
        }
        csv.push(',');
        csv.push_str(&csv_field(
            r.as_ref().and_then(|r| r.error.as_deref()).unwrap_or(""),
        ));
        csv.push('\n');
    }
    csv
}

/// index.html: a figure per job with its pictures and numbers, or why it failed.
fn index_html(
    manifest: &Manifest,
    jobs: &[Job],
    rows: &[(String, Option<JobRecord>)],
    (done, failed, pending): (usize, usize, usize),
) -> String {
    let mut html = String::new();
    let _ = write!(
        html,
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>formcage batch: {}</title>\n<style>body{{font-family:sans-serif;margin:1.5em}} .g{{display:flex;flex-wrap:wrap;gap:1em}} figure{{margin:0;border:1px solid #ccc;padding:.5em;width:320px}} img{{max-width:100%;background:#eee}} table{{font-size:.85em;border-collapse:collapse}} td{{padding:0 .4em}} .failed{{color:#b00}}</style></head><body>\n<h1>formcage batch</h1><p>{} jobs: {done} done, {failed} failed, {pending} pending. <a href=\"summary.csv\">summary.csv</a> <a href=\"summary.json\">summary.json</a></p>\n<div class=\"g\">\n",
        esc(&manifest.path.display().to_string()),
        rows.len()
    );
    for (job, (key, r)) in jobs.iter().zip(rows) {
        let rel = job
            .dir
            .strip_prefix(&manifest.out)
            .unwrap_or(&job.dir)
            .to_string_lossy()
            .into_owned();
        let _ = write!(html, "<figure><figcaption><b>{}</b>", esc(key));
        match r {
            Some(r) if r.status == "done" => {
                for p in &r.pictures {
                    let _ = write!(
                        html,
                        "<a href=\"{0}/{1}\"><img src=\"{0}/{1}\" alt=\"{1}\"></a>",
                        esc(&rel),
                        esc(p)
                    );
                }
                html.push_str("<table>");
                for (k, v) in &r.numbers {
                    let _ = write!(
                        html,
                        "<tr><td>{}</td><td>{}</td></tr>",
                        esc(k),
                        esc(&num(Some(v)))
                    );
                }
                let _ = write!(
                    html,
                    "<tr><td>seconds</td><td>{:.3}</td></tr></table>",
                    r.seconds
                );
            }
            Some(r) => {
                let _ = write!(
                    html,
                    "<p class=\"failed\">failed: {}</p>",
                    esc(r.error.as_deref().unwrap_or(""))
                );
            }
            None => html.push_str("<p>pending</p>"),
        }
        html.push_str("</figcaption></figure>\n");
    }
    html.push_str("</div></body></html>\n");
    html
}
