//! The batch engines' files run commands the CLI accepts: each manifest's and script's
//! `twinpick` command is run here with `--list` (the runs its slice would make) under the
//! environment the engine gives it, and the merge steps get past argument parsing.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use yaml_rust2::{Yaml, YamlLoader};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `$(NAME)` (Kubernetes) and `$NAME` / `${NAME}` (shell) from `env`; the image's paths
/// (/opt/twinpick) as the checkout's.
fn expand(arg: &str, env: &BTreeMap<&str, String>) -> String {
    let mut out = arg.replace("/opt/twinpick", root().to_str().unwrap_or_default());
    for (name, value) in env {
        out = out
            .replace(&format!("$({name})"), value)
            .replace(&format!("${{{name}}}"), value)
            .replace(&format!("${name}"), value);
    }
    out
}

/// Runs the command with the environment, from `dir`; `--list` added where it sweeps.
fn run(args: &[String], env: &BTreeMap<&str, String>, dir: &Path) -> std::process::Output {
    assert_eq!(args.first().map(String::as_str), Some("sweep"), "{args:?}");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_twinpick"));
    cmd.current_dir(dir).args(args);
    if args.get(1).map(String::as_str) != Some("merge") {
        cmd.arg("--list");
    }
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().unwrap_or_else(|e| panic!("{e}"))
}

/// A sweep lists its slice; a merge fails only on the slices' folders not being there.
fn accepted(args: &[String], out: &std::process::Output, slices: usize) {
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if args.get(1).map(String::as_str) == Some("merge") {
        assert!(stderr.contains("cannot read a sweep"), "{args:?}: {stderr}");
        return;
    }
    assert!(out.status.success(), "{args:?}: {stderr}");
    let listed = stdout.lines().count();
    // 2 scenarios × 100 seeds over the slices.
    assert_eq!(listed, 200 / slices, "{args:?}: {stdout}");
}

fn container_args(doc: &Yaml) -> (Vec<String>, BTreeMap<&'static str, String>) {
    let container = &doc["spec"]["template"]["spec"]["containers"][0];
    let command = container["command"].as_vec().cloned().unwrap_or_default();
    assert_eq!(command.first().and_then(Yaml::as_str), Some("twinpick"));
    let args: Vec<String> = container["args"]
        .as_vec()
        .unwrap_or_else(|| panic!("no args"))
        .iter()
        .map(|a| match a {
            Yaml::String(s) => s.clone(),
            other => panic!("an argument that is not a string: {other:?}"),
        })
        .collect();
    let mut env = BTreeMap::new();
    for e in container["env"].as_vec().cloned().unwrap_or_default() {
        if let (Some(name), Some(value)) = (e["name"].as_str(), e["value"].as_str()) {
            let name: &'static str = Box::leak(name.to_string().into_boxed_str());
            env.insert(name, value.to_string());
        }
    }
    (args, env)
}

#[test]
fn the_kubernetes_jobs_run_commands_the_cli_accepts() {
    let dir = root().join("deploy/kubernetes");
    let load = |name: &str| {
        let text = std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{e}"));
        YamlLoader::load_from_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"))
    };
    let sweep = &load("sweep-job.yaml")[0];
    assert_eq!(sweep["spec"]["completionMode"].as_str(), Some("Indexed"));
    let completions = sweep["spec"]["completions"].as_i64().unwrap_or(0) as usize;
    let (args, mut env) = container_args(sweep);
    assert_eq!(
        env.get("TWINPICK_SHARDS").map(String::as_str),
        Some(completions.to_string().as_str()),
        "TWINPICK_SHARDS and completions must agree"
    );
    let claim =
        sweep["spec"]["template"]["spec"]["volumes"][0]["persistentVolumeClaim"]["claimName"]
            .as_str();
    let volume = &load("results-volume.yaml")[0];
    assert_eq!(claim, volume["metadata"]["name"].as_str());
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    for index in [0, completions - 1] {
        env.insert("JOB_COMPLETION_INDEX", index.to_string());
        let expanded: Vec<String> = args.iter().map(|a| expand(a, &env)).collect();
        assert!(expanded.iter().all(|a| !a.contains("$(")), "{expanded:?}");
        accepted(&expanded, &run(&expanded, &env, tmp.path()), completions);
    }
    let merge = &load("merge-job.yaml")[0];
    let (args, env) = container_args(merge);
    let shards: Vec<&String> = args.iter().filter(|a| a.contains("shard-")).collect();
    assert_eq!(shards.len(), completions, "the merge reads every slice");
    let expanded: Vec<String> = args.iter().map(|a| expand(a, &env)).collect();
    accepted(&expanded, &run(&expanded, &env, tmp.path()), completions);
}

/// The `twinpick …` line of a batch script, split as the shell would (double quotes only).
fn script_command(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{e}"));
    let line = text
        .lines()
        .find(|l| !l.trim_start().starts_with('#') && l.contains("twinpick "))
        .unwrap_or_else(|| panic!("no twinpick command in {}", path.display()));
    let after = &line[line.find("twinpick ").map_or(0, |i| i + "twinpick ".len())..];
    let mut words = Vec::new();
    let mut word = String::new();
    let mut quoted = false;
    for c in after.chars() {
        match c {
            '"' => quoted = !quoted,
            ' ' if !quoted => {
                if !word.is_empty() {
                    words.push(std::mem::take(&mut word));
                }
            }
            c => word.push(c),
        }
    }
    if !word.is_empty() {
        words.push(word);
    }
    words
}

fn array_size(path: &Path) -> usize {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{e}"));
    let spec = text
        .lines()
        .find_map(|l| l.strip_prefix("#SBATCH --array="))
        .unwrap_or_else(|| panic!("no --array"));
    let (lo, hi) = spec.split_once('-').unwrap_or((spec, spec));
    let n = |s: &str| {
        s.trim()
            .parse::<usize>()
            .unwrap_or_else(|e| panic!("{s}: {e}"))
    };
    n(hi) - n(lo) + 1
}

#[test]
fn the_slurm_array_runs_commands_the_cli_accepts() {
    let dir = root().join("deploy/slurm");
    let tasks = array_size(&dir.join("sweep.sbatch"));
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    // The script runs from the folder that holds scenarios/.
    let work = root();
    let sweep = script_command(&dir.join("sweep.sbatch"));
    for task in [0, tasks - 1] {
        let env: BTreeMap<&str, String> = [
            ("SLURM_ARRAY_TASK_ID", task.to_string()),
            ("SLURM_ARRAY_TASK_MIN", "0".to_string()),
            ("SLURM_ARRAY_TASK_COUNT", tasks.to_string()),
            ("SLURM_CPUS_PER_TASK", "2".to_string()),
        ]
        .into_iter()
        .collect();
        let expanded: Vec<String> = sweep.iter().map(|a| expand(a, &env)).collect();
        assert!(expanded.iter().all(|a| !a.contains('$')), "{expanded:?}");
        accepted(&expanded, &run(&expanded, &env, &work), tasks);
    }
    let merge = script_command(&dir.join("merge.sbatch"));
    let shards = merge.iter().filter(|a| a.contains("shard-")).count();
    assert_eq!(shards, tasks, "the merge reads every task's slice");
    let out: Vec<String> = merge
        .iter()
        .map(|a| a.replace("results/", &format!("{}/", tmp.path().display())))
        .collect();
    accepted(&out, &run(&out, &BTreeMap::new(), &work), tasks);
}

#[test]
fn the_container_copies_what_is_there() {
    let file = root().join("deploy/Containerfile");
    let text = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        text.contains("mesa-vulkan-drivers"),
        "the software Vulkan driver"
    );
    assert!(text.contains("cargo build --release"));
    for line in text
        .lines()
        .filter(|l| l.starts_with("COPY --from=build /src/"))
    {
        let source = line
            .split_whitespace()
            .nth(2)
            .and_then(|s| s.strip_prefix("/src/"))
            .unwrap_or_default();
        if source.starts_with("target/") {
            continue;
        }
        assert!(
            root().join(source).exists(),
            "{line}: {source} is not in the checkout"
        );
    }
}
