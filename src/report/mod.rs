//! A run's report: `report.json` for machines, `report.md` for people, and its pictures (the
//! first frame the cell decided on with its detections and chosen grasp, and plots of the
//! positioning errors, the cycles, the frame times and a fed belt's running counts), plus the
//! short table the terminal shows.

pub(crate) mod chart;
mod feed_plot;
mod pictures;
pub mod plots;
mod text;

use crate::error::Result;
use crate::run::{RunOutput, RunReport};
pub use chart::{Plot, PlotError};
use std::path::{Path, PathBuf};
use twinpick_files::{create_dir, write};

pub use text::{markdown, table};

/// The files a report wrote.
#[derive(Debug, Clone)]
pub struct Written {
    pub json: PathBuf,
    pub markdown: PathBuf,
    pub pictures: Vec<PathBuf>,
}

/// Writes `report.json`, `report.md` and the pictures into `dir`.
pub fn write_report(dir: &Path, output: &RunOutput) -> Result<Written> {
    create_dir(dir, "create report folder")?;
    let json = dir.join("report.json");
    let text = serde_json::to_string_pretty(&output.report).map_err(|e| crate::Error::Setting {
        what: "report",
        expected: "a report serde_json can write",
        got: e.to_string(),
    })?;
    write(&json, "write report", text + "\n")?;
    let mut pictures = Vec::new();
    if let Some(first) = &output.first_frame {
        let path = dir.join("first_frame.png");
        pictures::first_frame(first)
            .save(&path)
            .map_err(|e| image_error(&path, e))?;
        pictures.push(path);
    }
    let r = &output.report;
    let plots: [(&str, bool, Plot<RunReport>); 5] = [
        (
            "positioning.png",
            !r.attempts.is_empty(),
            plots::positioning,
        ),
        (
            "misses.png",
            r.attempts.iter().any(|a| a.tcp_xy_m.is_some()),
            plots::misses_on_belt,
        ),
        (
            "cycles.png",
            !plots::cycles(r).is_empty(),
            plots::cycle_timeline,
        ),
        ("frame_times.png", !r.frames.is_empty(), plots::frame_times),
        ("feed.png", r.totals.feed.is_some(), feed_plot::feed),
    ];
    for (name, has_data, plot) in plots {
        if !has_data {
            continue;
        }
        let path = dir.join(name);
        plot(r)
            .map_err(|source| crate::Error::Plot {
                path: path.clone(),
                source,
            })?
            .save(&path)
            .map_err(|e| image_error(&path, e))?;
        pictures.push(path);
    }
    let markdown_path = dir.join("report.md");
    write(&markdown_path, "write report", markdown(output, &pictures))?;
    Ok(Written {
        json,
        markdown: markdown_path,
        pictures,
    })
}

fn image_error(path: &Path, e: image::ImageError) -> crate::Error {
    crate::Error::Io(twinpick_files::IoError::new(
        "write picture",
        path,
        std::io::Error::other(e.to_string()),
    ))
}
