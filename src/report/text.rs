//! The report as text: the terminal's short table and the Markdown page.

use crate::run::{RunOutput, RunReport};
use std::fmt::Write;
use std::path::PathBuf;

fn opt(v: Option<f64>, unit: &str) -> String {
    v.map_or("-".into(), |v| format!("{v:.1} {unit}"))
}

/// The few lines a run prints when it ends.
pub fn table(r: &RunReport) -> String {
    let t = &r.totals;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} (seed {}, {} trial{}, {} build): {}",
        r.scenario,
        r.seed,
        r.trials,
        if r.trials == 1 { "" } else { "s" },
        r.build,
        if r.passed { "PASSED" } else { "FAILED" }
    );
    if let Some(c) = &r.calibration {
        let _ = writeln!(
            s,
            "  calibration ({}, {} points): {:.2} mm, {:.3}° from the true pose; residual rms {:.2} mm",
            c.method, c.points, c.translation_error_mm, c.rotation_error_deg, c.rms_mm
        );
    }
    let _ = writeln!(s, "  positioning     {}", t.positioning);
    let _ = writeln!(s, "  grasp (in bin)  {}", t.grasp);
    let _ = writeln!(s, "  classification  {}", t.classification);
    let _ = writeln!(s, "  decisions       {}", t.decisions);
    let _ = writeln!(s, "  detection       {}", t.detection);
    let _ = writeln!(
        s,
        "  attempts {}, wrong picks {}, knocked over {}, cycle mean {} (max {}), frame to decision mean {} (p95 {})",
        t.attempts,
        t.wrong_picks,
        t.knocked_over,
        opt(t.mean_cycle_s, "s"),
        opt(t.max_cycle_s, "s"),
        opt(t.mean_frame_ms, "ms"),
        opt(t.p95_frame_ms, "ms"),
    );
    if let Some(f) = &t.feed {
        let rows: Vec<String> = feed_rows(f)
            .iter()
            .map(|(what, value)| format!("{what} {value}"))
            .collect();
        let _ = writeln!(s, "  {}", rows.join("; "));
        let _ = writeln!(s, "  the cell's time: {}", split(&t.time_split));
    }
    if let Some(f) = &t.faults {
        let _ = writeln!(
            s,
            "  faults: {} injected, {} met, {} detected, {} recovered from, in {} on average; {:.1} s lost",
            f.injected,
            f.met,
            f.detected,
            f.recovered,
            opt(f.mean_recovery_s, "s"),
            f.time_lost_s
        );
    }
    for c in r.checks.iter().filter(|c| !c.passed) {
        let _ = writeln!(
            s,
            "  below threshold: {} {} (wanted {})",
            c.what, c.got, c.wanted
        );
    }
    for e in &r.trial_errors {
        let _ = writeln!(s, "  {e}");
    }
    s
}

/// A fed belt's figures, named.
fn feed_rows(f: &crate::run::feed::FeedTotals) -> [(&'static str, String); 5] {
    [
        (
            "fed (wanted)",
            format!("{} ({})", f.arrived, f.wanted_arrived),
        ),
        (
            "wanted binned, a minute of offered",
            format!(
                "{}, {:.2} of {:.2}",
                f.wanted_binned, f.picks_per_min, f.offered_per_min
            ),
        ),
        ("wanted missed (off the belt's end)", f.missed.to_string()),
        ("unwanted let pass", f.rejected_unwanted.to_string()),
        ("lost (out of the cell)", f.lost.to_string()),
    ]
}

/// The time split as shares of its whole.
fn split(t: &crate::run::feed::TimeSplit) -> String {
    let whole = t.total_s();
    let share = |v: f64| {
        if whole > 0.0 { 100.0 * v / whole } else { 0.0 }
    };
    format!(
        "looking {:.0} %, waiting {:.0} %, moving {:.0} %, grasping {:.0} % of {:.1} s",
        share(t.perception_s),
        share(t.waiting_s),
        share(t.motion_s),
        share(t.grasp_s),
        whole
    )
}

/// What each picture shows, by its file name.
fn caption(name: &str) -> &'static str {
    match name {
        "first_frame.png" => {
            "The first frame the cell decided on: each detection's box and number, the chosen grasp (white cross: TCP; red: finger 0; yellow: the others)."
        }
        "positioning.png" => {
            "The positioning error of each attempt in order, against the scenario's tolerance; a cross where no object was there to measure against."
        }
        "misses.png" => {
            "Where each grasp landed, relative to where the cell meant it to (base frame x and y): a bias shows as points off the centre."
        }
        "cycles.png" => {
            "Every cycle that went home, as its phases in sim time from the capture: the approach, the descent, the grasp and lift, the carry to the bin, the way home."
        }
        "feed.png" => {
            "A fed belt over time: the wanted objects that had arrived, those the cell had binned and those that had ridden off the belt's end, as running counts (the trials one after another)."
        }
        "frame_times.png" => {
            "The wall time from a frame to the cell's decision (segmentation and classification), frame by frame."
        }
        _ => "",
    }
}

/// The Markdown page beside `report.json`.
pub fn markdown(output: &RunOutput, pictures: &[PathBuf]) -> String {
    let r = &output.report;
    let t = &r.totals;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# {}: {}\n",
        r.scenario,
        if r.passed { "passed" } else { "failed" }
    );
    if !r.description.is_empty() {
        let _ = writeln!(s, "{}\n", r.description);
    }
    let _ = writeln!(
        s,
        "`{}`, seed {}, {} trial(s), {} build. Rates with 95 % Wilson intervals.\n",
        r.source, r.seed, r.trials, r.build
    );
    let _ = writeln!(s, "| check | threshold | result | |\n|---|---|---|---|");
    for c in &r.checks {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            c.what,
            c.wanted,
            c.got,
            if c.passed { "ok" } else { "**below**" }
        );
    }
    let _ = writeln!(s, "\n| measure | value |\n|---|---|");
    for (name, rate) in [
        (
            "positioning (wanted objects, first attempt)",
            &t.positioning,
        ),
        ("grasp (wanted objects in the bin)", &t.grasp),
        ("classification (sightings, every frame)", &t.classification),
        ("decisions (picks decided on the true class)", &t.decisions),
        ("detection (wanted objects seen)", &t.detection),
    ] {
        let _ = writeln!(s, "| {name} | {rate} |");
    }
    let _ = writeln!(s, "| attempts | {} |", t.attempts);
    let _ = writeln!(s, "| wrong picks | {} |", t.wrong_picks);
    let _ = writeln!(
        s,
        "| standing objects knocked over by the approach | {} |",
        t.knocked_over
    );
    let _ = writeln!(
        s,
        "| cycle, mean / max (sim) | {} / {} |",
        opt(t.mean_cycle_s, "s"),
        opt(t.max_cycle_s, "s")
    );
    let _ = writeln!(
        s,
        "| frame to decision, mean / p95 (wall) | {} / {} |",
        opt(t.mean_frame_ms, "ms"),
        opt(t.p95_frame_ms, "ms")
    );
    let _ = writeln!(
        s,
        "| segmentation / classification, mean (wall) | {} / {} |",
        opt(t.mean_segmentation_ms, "ms"),
        opt(t.mean_classification_ms, "ms")
    );
    let _ = writeln!(s, "| the cell's time (sim) | {} |", split(&t.time_split));
    if let Some(f) = &t.feed {
        for (what, value) in feed_rows(f) {
            let _ = writeln!(s, "| {what} | {value} |");
        }
    }
    if let Some(f) = &t.faults {
        let _ = writeln!(
            s,
            "| faults injected / met / detected / recovered from | {} / {} / {} / {} |",
            f.injected, f.met, f.detected, f.recovered
        );
        let _ = writeln!(
            s,
            "| time from a fault to recovery, mean (sim) | {} |",
            opt(f.mean_recovery_s, "s")
        );
        let _ = writeln!(
            s,
            "| time lost to the faults: waiting, ignored closes, failed picks (sim) | {:.1} s |",
            f.time_lost_s
        );
    }
    let _ = writeln!(s, "\n## Pictures\n");
    for p in pictures {
        let name = p
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned());
        let caption = caption(&name);
        let _ = writeln!(s, "![{name}]({name})\n\n{caption}\n");
    }
    if let Some(first) = &output.first_frame {
        let _ = writeln!(
            s,
            "| # | class | confidence | base x, y (m) | height (m) |\n|---|---|---|---|---|"
        );
        for (i, seen) in first.sightings.iter().enumerate() {
            let _ = writeln!(
                s,
                "| {i} | {} | {:.2} | {:.3}, {:.3} | {:.3} |",
                seen.class.as_deref().unwrap_or("-"),
                seen.confidence,
                seen.centre_m.x,
                seen.centre_m.y,
                seen.height_m
            );
        }
    }
    if let Some(c) = &r.calibration {
        let _ = writeln!(
            s,
            "\n## Calibration\n\n{} with {} points: {:.2} mm and {:.3}° from the camera's true pose; residuals {} mm (rms {:.2} mm).",
            c.method,
            c.points,
            c.translation_error_mm,
            c.rotation_error_deg,
            c.residuals_mm
                .iter()
                .map(|r| format!("{r:.2}"))
                .collect::<Vec<_>>()
                .join(", "),
            c.rms_mm
        );
        for m in &c.missed {
            let _ = writeln!(s, "- marker not used at {m}");
        }
    }
    let _ = writeln!(
        s,
        "\n## Attempts\n\n| trial | object | class seen | wanted | error (mm) | lifted | released | cycle (s) | failure |\n|---|---|---|---|---|---|---|---|---|"
    );
    for a in &r.attempts {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            a.trial,
            if a.name.is_empty() { "(none)" } else { &a.name },
            a.class_seen,
            a.wanted,
            a.position_error_m
                .map_or("-".into(), |e| format!("{:.1}", e * 1e3)),
            a.lifted,
            a.released,
            a.cycle_s.map_or("-".into(), |c| format!("{c:.1}")),
            a.failure.as_deref().unwrap_or("")
        );
    }
    if !r.faults.is_empty() {
        let _ = writeln!(
            s,
            "\n## Faults\n\n| trial | fault | at (s) | what it did | detected | after (s) | recovered | after (s) | lost (s) |\n|---|---|---|---|---|---|---|---|---|"
        );
        let after = |t: Option<f64>| t.map_or("-".into(), |t| format!("{t:.1}"));
        for f in &r.faults {
            let _ = writeln!(
                s,
                "| {} | {} | {:.1} | {} | {} | {} | {} | {} | {} |",
                f.trial,
                f.kind.name(),
                f.at_s,
                f.note,
                match (&f.detected, f.met) {
                    (Some(how), _) => how.as_str(),
                    (None, false) => "not met: the cell did not need what it broke",
                    (None, true) => "not detected",
                },
                after(f.detected_after_s),
                f.recovered.as_deref().unwrap_or("-"),
                after(f.recovered_after_s),
                after(f.time_lost_s)
            );
        }
    }
    if !r.skips.is_empty() {
        let _ = writeln!(
            s,
            "\n## Left alone\n\n| trial | sim time (s) | class | at x, y (m) | why |\n|---|---|---|---|---|"
        );
        for k in &r.skips {
            let _ = writeln!(
                s,
                "| {} | {:.1} | {} | {:.3}, {:.3} | {} |",
                k.trial, k.time_s, k.class, k.position_m[0], k.position_m[1], k.reason
            );
        }
    }
    let _ = writeln!(
        s,
        "\n## Objects\n\n| trial | object | wanted | seen in frames | classified right | attempts | positioned | in bin |\n|---|---|---|---|---|---|---|---|"
    );
    for o in &r.objects {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            o.trial,
            o.name,
            o.wanted,
            o.frames_seen,
            o.frames_right,
            o.attempts,
            o.positioned,
            o.in_bin
        );
    }
    s
}
