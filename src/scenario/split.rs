//! A scenario file is a scene file with the scenario's own tables beside the scene's. Each
//! half is parsed by its own strict reader from a copy of the text with the other half's lines
//! blanked, so every message keeps the line it has in the file.

/// Tables that belong to the scenario rather than the scene.
const SCENARIO_TABLES: [&str; 2] = ["scenario", "cell"];

/// The table a header line opens (`[a.b]` or `[[a.b]]`), if the line is one.
fn header_table(line: &str) -> Option<&str> {
    let t = line.trim();
    let t = t.split('#').next().unwrap_or("").trim_end();
    let inner = t
        .strip_prefix("[[")
        .and_then(|r| r.strip_suffix("]]"))
        .or_else(|| t.strip_prefix('[').and_then(|r| r.strip_suffix(']')))?;
    let name = inner.trim();
    let first = name.chars().next()?;
    (first.is_ascii_alphabetic() || first == '_' || first == '"').then_some(name)
}

fn is_scenario_table(name: &str) -> bool {
    let top = name
        .split('.')
        .next()
        .unwrap_or("")
        .trim()
        .trim_matches('"');
    SCENARIO_TABLES.contains(&top)
}

/// The scene's text and the scenario's text, line for line with the original.
pub fn split(text: &str) -> (String, String) {
    let mut scene = String::with_capacity(text.len());
    let mut scenario = String::with_capacity(text.len());
    let mut in_scenario = false;
    for line in text.split_inclusive('\n') {
        if let Some(name) = header_table(line) {
            in_scenario = is_scenario_table(name);
        }
        let end = if line.ends_with('\n') { "\n" } else { "" };
        if in_scenario {
            scenario.push_str(line);
            scene.push_str(end);
        } else {
            scene.push_str(line);
            scenario.push_str(end);
        }
    }
    (scene, scenario)
}

/// The line a dotted field (`scenario.pass.grasp`, `conveyor.width_m`, `object[1].xy_m`) is
/// written on, when it can be found: the key's line inside its table, or the table's header.
pub fn line_of(text: &str, field: &str) -> Option<usize> {
    let (table, key) = match field.rsplit_once('.') {
        Some((t, k)) => (t, k),
        None => ("", field),
    };
    // `object[1]` is the second `[[object]]`.
    let (table, index) = match table.split_once('[') {
        Some((t, rest)) => (t, rest.trim_end_matches(']').parse::<usize>().ok()),
        None => (table, None),
    };
    let mut in_table = table.is_empty();
    let mut seen = 0usize;
    let mut header_line = None;
    for (n, line) in text.lines().enumerate() {
        if let Some(name) = header_table(line) {
            in_table = name == table
                && index.is_none_or(|i| {
                    let here = seen == i;
                    seen += 1;
                    here
                });
            if in_table {
                header_line = Some(n + 1);
            }
            continue;
        }
        if in_table {
            let t = line.trim_start();
            if let Some(rest) = t.strip_prefix(key)
                && rest.trim_start().starts_with('=')
            {
                return Some(n + 1);
            }
        }
    }
    header_line
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "objects_dir = \"x\"\n[conveyor]\nspeed_mps = 0.1\n\n[scenario]\nwanted = [\n  \"a\",\n]\n[scenario.pass]\ngrasp = 2.0\n[[object]]\nfamily = \"ball\"\n[[object]]\nfamily = \"apple\"\n";

    #[test]
    fn each_half_keeps_its_lines_where_they_were() {
        let (scene, scenario) = split(TEXT);
        assert_eq!(scene.lines().count(), TEXT.lines().count());
        assert_eq!(scenario.lines().count(), TEXT.lines().count());
        assert_eq!(scene.lines().nth(2), Some("speed_mps = 0.1"));
        assert_eq!(scene.lines().nth(4), Some(""));
        assert_eq!(scenario.lines().nth(9), Some("grasp = 2.0"));
        assert_eq!(scenario.lines().nth(11), Some(""));
        assert_eq!(scene.lines().nth(11), Some("family = \"ball\""));
    }

    #[test]
    fn fields_are_found_on_their_lines() {
        assert_eq!(line_of(TEXT, "scenario.pass.grasp"), Some(10));
        assert_eq!(line_of(TEXT, "conveyor.speed_mps"), Some(3));
        assert_eq!(line_of(TEXT, "object[1].family"), Some(14));
        assert_eq!(line_of(TEXT, "scenario.wanted"), Some(6));
        assert_eq!(line_of(TEXT, "scenario.pass.cycle_s"), Some(9));
        assert_eq!(line_of(TEXT, "objects_dir"), Some(1));
    }
}
