//! The classifier end to end on a small tree written in the Washington RGB-D layout: the
//! loader, a short stage-wise training run, model files, resume.

use std::path::Path;
use twinpick_perception::RgbImage;
use twinpick_perception::classifier::store::{self, ModelMeta, Precision};
use twinpick_perception::classifier::train::{self, Quiet, RunDir, TrainConfig};
use twinpick_perception::classifier::{Classifier, ClassifierConfig};
use twinpick_perception::crop::CropConfig;
use twinpick_perception::dataset::washington::{self, CropImages, LoadConfig};
use twinpick_perception::rng::SplitMix64;

const CATEGORIES: [&str; 3] = ["apple", "cereal_box", "soda_can"];

/// A crop of category `c`: a red disc on a high dome, a blue box on a flat top, or green
/// stripes on a ridge; each frame shifted and sized at random, with noise.
fn crop(c: usize, rng: &mut SplitMix64) -> CropImages {
    let (w, h) = (
        24 + (rng.next_u64() % 12) as u32,
        24 + (rng.next_u64() % 12) as u32,
    );
    let mut rgb = Vec::new();
    let mut depth = Vec::new();
    let mut mask = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (x as f32 / w as f32 - 0.5, y as f32 / h as f32 - 0.5);
            let r2 = fx * fx + fy * fy;
            let noise = (rng.next_u64() % 30) as u8;
            let (colour, z, inside) = match c {
                0 => ([200, 30 + noise, 30], 900.0 + 400.0 * r2, r2 < 0.2),
                1 => (
                    [30, 40 + noise, 190],
                    880.0,
                    fx.abs() < 0.4 && fy.abs() < 0.4,
                ),
                _ => {
                    let stripe = if (x / 3) % 2 == 0 { 220 } else { 60 };
                    (
                        [40, stripe, 50 + noise],
                        900.0 + 150.0 * fx.abs(),
                        fx.abs() < 0.3,
                    )
                }
            };
            rgb.push(if inside { colour } else { [90 + noise, 90, 90] });
            depth.push(if inside { z as u16 } else { 1000 });
            mask.push(inside);
        }
    }
    CropImages {
        rgb: RgbImage {
            width: w,
            height: h,
            pixels: rgb,
        },
        depth_mm: depth,
        mask,
    }
}

/// 3 categories x 2 instances x `frames` frames in video 1, and a trials file.
fn write_tree(root: &Path, frames: u32) {
    let mut rng = SplitMix64::new(5);
    for (c, category) in CATEGORIES.iter().enumerate() {
        for n in 1..=2 {
            for frame in 1..=frames {
                let id = format!("{category}_{n}");
                washington::write_frame(root, &id, 1, frame, &crop(c, &mut rng)).expect("write");
            }
        }
    }
    let trials: Vec<Vec<String>> = (1..=2)
        .map(|n| CATEGORIES.iter().map(|c| format!("{c}_{n}")).collect())
        .collect();
    std::fs::write(
        root.join(washington::TRIALS_FILE),
        washington::format_trials(&trials),
    )
    .expect("trials");
}

#[test]
fn the_loader_reads_the_layout_keeps_every_fifth_frame_and_the_trials() {
    let dir = tempfile::tempdir().expect("tmp");
    write_tree(dir.path(), 12);
    let data = washington::load(dir.path(), &LoadConfig::default()).expect("loads");
    assert_eq!(data.classes, CATEGORIES.map(String::from));
    // Frames 1, 6 and 11 of each instance's video.
    assert_eq!(data.samples.len(), 3 * 2 * 3);
    let (_, frames) = washington::scan(dir.path(), 5).expect("scan");
    let kept: Vec<u32> = frames
        .iter()
        .filter(|f| f.instance == "apple_1")
        .map(|f| f.frame)
        .collect();
    assert_eq!(kept, [1, 6, 11]);
    assert_eq!(data.trials.len(), 2);
    assert_eq!(data.trials[1], ["apple_2", "cereal_box_2", "soda_can_2"]);
    let (train, test) = data.split(&data.trials[0]);
    assert_eq!((train.len(), test.len()), (9, 9));
    assert!(
        test.iter()
            .all(|&i| data.samples[i].instance.ends_with("_1"))
    );
    let s = &data.samples[0];
    assert_eq!(
        (s.input.rgb.len(), s.input.depth.len()),
        (3 * 64 * 64, 64 * 64)
    );
}

#[test]
fn the_loader_names_what_is_wrong() {
    let dir = tempfile::tempdir().expect("tmp");
    write_tree(dir.path(), 2);
    let lonely = dir.path().join("apple/apple_1/apple_1_1_1_depthcrop.png");
    std::fs::remove_file(&lonely).expect("rm");
    let err = washington::scan(dir.path(), 1)
        .expect_err("no depth")
        .to_string();
    assert!(
        err.contains("apple_1_1_1_depthcrop.png") && err.contains("apple_1_1_1_crop.png"),
        "{err}"
    );

    let dir = tempfile::tempdir().expect("tmp");
    write_tree(dir.path(), 2);
    std::fs::create_dir_all(dir.path().join("apple/pear_3")).expect("mkdir");
    let err = washington::scan(dir.path(), 1)
        .expect_err("bad folder")
        .to_string();
    assert!(
        err.contains("pear_3") && err.contains("apple_<number>"),
        "{err}"
    );

    let err = washington::parse_trials("apple_1\n", Path::new("t.txt"))
        .expect_err("no header")
        .to_string();
    assert!(err.contains("line 1") && err.contains("trial"), "{err}");
}

static CPU: std::sync::LazyLock<burn::tensor::Device> =
    std::sync::LazyLock::new(burn::tensor::Device::flex);

fn job<'a>(
    data: &'a twinpick_perception::dataset::Dataset,
    train: &'a [usize],
    test: &'a [usize],
    config: &'a TrainConfig,
    run: &'a RunDir,
    resume: bool,
) -> train::Job<'a> {
    train::Job {
        data,
        train,
        test,
        config,
        run,
        resume,
        device: &CPU,
    }
}

/// The tree of `write_tree` with `frames` frames per instance, loaded with every frame kept.
fn tiny_set(frames: u32) -> (tempfile::TempDir, twinpick_perception::dataset::Dataset) {
    let dir = tempfile::tempdir().expect("tmp");
    let data_dir = dir.path().join("data");
    write_tree(&data_dir, frames);
    let every = LoadConfig {
        every: 1,
        ..LoadConfig::default()
    };
    let data = washington::load(&data_dir, &every).expect("loads");
    (dir, data)
}

fn quick_config(epochs: usize) -> TrainConfig {
    TrainConfig {
        batch_size: 8,
        epochs,
        drop_epoch: epochs,
        seed: 3,
        ..TrainConfig::default()
    }
}

#[test]
fn a_short_run_learns_the_tiny_set_and_its_files_reload_to_the_same_outputs() {
    let (dir, data) = tiny_set(10);
    let (train_idx, test_idx) = data.split(&data.trials[0]);
    let run = RunDir::in_folder(&dir.path().join("run"));
    let config = quick_config(4);
    let trained = train::train(
        job(&data, &train_idx, &test_idx, &config, &run, false),
        &mut Quiet,
    )
    .expect("trains");

    let metrics = std::fs::read_to_string(&run.metrics).expect("csv");
    let rows: Vec<Vec<&str>> = metrics
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 12, "{metrics}");
    for stage in ["rgb", "depth", "fusion"] {
        let loss: Vec<f64> = rows
            .iter()
            .filter(|r| r[0] == stage)
            .map(|r| r[3].parse().expect("loss"))
            .collect();
        assert!(loss[3] < loss[0] * 0.8, "{stage} loss falls: {loss:?}");
    }
    let fused_test: f64 = rows[11][6].parse().expect("accuracy");
    assert!(
        fused_test > 0.8,
        "held-out accuracy {fused_test} against 1/3 by chance\n{metrics}"
    );

    let meta = ModelMeta::new(data.classes.clone(), CropConfig::default());
    let model_dir = dir.path().join("model");
    store::save(&trained.model, &meta, &model_dir).expect("save");
    let device = burn::tensor::Device::flex();
    let classifier = Classifier::from_model(trained.model.clone(), meta.clone(), device.clone());
    let inputs: Vec<_> = test_idx
        .iter()
        .map(|&i| data.samples[i].input.clone())
        .collect();
    let before = classifier.classify(&inputs).expect("classify");
    let loaded = Classifier::load(&model_dir, &ClassifierConfig::default(), &device).expect("load");
    let after = loaded.classify(&inputs).expect("classify");
    assert_eq!(before, after, "save -> load gives identical outputs");

    // Half-precision weights: the same classes, probabilities within 1e-2.
    let half_dir = dir.path().join("half");
    store::save(
        &trained.model,
        &ModelMeta {
            precision: Precision::F16,
            ..meta
        },
        &half_dir,
    )
    .expect("save");
    let half = Classifier::load(&half_dir, &ClassifierConfig::default(), &device).expect("load");
    for (a, b) in before.iter().zip(half.classify(&inputs).expect("classify")) {
        assert_eq!(a.class, b.class);
        assert!((a.confidence - b.confidence).abs() < 1e-2);
    }

    // A cell that expects other classes refuses the model, naming both lists.
    let wrong = ClassifierConfig {
        classes: vec!["apple".into(), "bowl".into(), "soda_can".into()],
        ..ClassifierConfig::default()
    };
    let err = Classifier::load(&model_dir, &wrong, &device)
        .expect_err("classes differ")
        .to_string();
    assert!(
        err.contains("bowl") && err.contains("cereal_box") && err.contains("model.json"),
        "{err}"
    );
}

#[test]
fn an_interrupted_run_resumes_after_its_last_epoch() {
    let (dir, data) = tiny_set(4);
    let all: Vec<usize> = (0..data.samples.len()).collect();
    let run = RunDir::in_folder(&dir.path().join("run"));
    // One epoch per stage, then the same run asked for two: each stage continues at epoch 2.
    train::train(
        job(&data, &all, &[], &quick_config(1), &run, false),
        &mut Quiet,
    )
    .expect("first");
    let mut config = quick_config(2);
    config.drop_epoch = 2;
    train::train(job(&data, &all, &[], &config, &run, true), &mut Quiet).expect("resumed");
    let metrics = std::fs::read_to_string(&run.metrics).expect("csv");
    let keys: Vec<String> = metrics
        .lines()
        .skip(1)
        .map(|l| l.split(',').take(2).collect::<Vec<_>>().join(" "))
        .collect();
    // The checkpoint says fusion finished epoch 1, so earlier stages count as done and only
    // fusion's second epoch runs.
    assert_eq!(
        keys,
        ["rgb 1", "depth 1", "fusion 1", "fusion 2"],
        "{metrics}"
    );
}

/// The losses and accuracies a run wrote, without its wall times.
fn learned(run: &RunDir) -> Vec<String> {
    let metrics = std::fs::read_to_string(&run.metrics).expect("csv");
    let header: Vec<&str> = metrics
        .lines()
        .next()
        .unwrap_or_default()
        .split(',')
        .collect();
    metrics
        .lines()
        .skip(1)
        .map(|row| {
            row.split(',')
                .zip(&header)
                .filter(|(_, name)| !name.contains("seconds"))
                .map(|(value, _)| value)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

#[test]
fn two_runs_at_once_learn_what_each_learns_alone() {
    // burn draws every random number from one generator per process; a run beside another,
    // or beside a network drawn at random, must still draw the sequence its seed gives.
    let (dir, data) = tiny_set(4);
    let (train_idx, test_idx) = data.split(&data.trials[0]);
    let config = quick_config(1);
    let run = |name: &str| {
        let run = RunDir::in_folder(&dir.path().join(name));
        train::train(
            job(&data, &train_idx, &test_idx, &config, &run, false),
            &mut Quiet,
        )
        .expect("trains");
        learned(&run)
    };
    let alone = run("alone");
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(|| run("a"));
        let b = s.spawn(|| run("b"));
        let device = burn::tensor::Device::flex();
        for _ in 0..4 {
            let _ = twinpick_perception::classifier::model::TwoStream::new(3, &device);
        }
        (a.join().expect("run a"), b.join().expect("run b"))
    });
    assert_eq!(a, alone, "a run beside another learned something else");
    assert_eq!(b, alone, "a run beside another learned something else");
}
