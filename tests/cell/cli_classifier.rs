//! `twinpick model summary`, `dataset synth`, `train` and `eval` end to end on a tiny set.

use crate::common::twinpick;

#[test]
fn the_summary_prints_the_papers_parameter_count() {
    let (code, out, err) = twinpick(&["model", "summary", "--classes", "51"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("11,684,019"), "{out}");
    assert!(out.contains("11,685,939"), "{out}");
    assert!(
        out.contains("rgb.flatten") && out.contains("[1, 10368]"),
        "{out}"
    );
    let (code, _, err) = twinpick(&["model", "summary", "--classes", "1"]);
    assert_eq!(code, 2);
    assert!(err.contains("--classes"), "{err}");
}

#[test]
fn a_synthetic_set_trains_evaluates_and_refuses_a_mismatched_model() {
    let dir = tempfile::tempdir().expect("tmp");
    let data = dir.path().join("data");
    let data_s = data.to_str().expect("utf-8");
    let (code, out, err) = twinpick(&[
        "dataset",
        "synth",
        data_s,
        "--crops-per-instance",
        "2",
        "--seed",
        "4",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("110 crops of 55 instances in 11 classes"),
        "{out}"
    );
    let manifest: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(data.join("manifest.json")).expect("manifest"),
    )
    .expect("json");
    assert_eq!(manifest["crops"], 110);
    assert_eq!(manifest["crops_per_class"]["banana"], 10);
    // Video 4 holds the crops of shapes with no upright; the others one resting pose each.
    assert!(
        data.join("banana/banana_3/banana_3_4_2_depthcrop.png")
            .is_file()
    );
    assert_eq!(manifest["videos"]["3"], "lying");
    let per_pose = &manifest["crops_per_pose"];
    let pose_total: u64 = ["standing", "leaning", "lying", "any (no upright)"]
        .iter()
        .map(|p| per_pose[p].as_u64().unwrap_or(0))
        .sum();
    assert_eq!(pose_total, 110, "{per_pose}");
    assert_eq!(per_pose["any (no upright)"], 50, "{per_pose}");
    assert!(
        per_pose["lying"].as_u64().unwrap_or(0) >= 5,
        "a set with objects on their side: {per_pose}"
    );
    assert!(
        std::fs::read_to_string(data.join("testinstance_ids.txt"))
            .expect("trials")
            .contains("******trial 5******")
    );

    // The shipped model on new frames of the instances it was trained on (its set had seed 1).
    let crops: Vec<String> = std::fs::read_dir(&data)
        .expect("data")
        .flat_map(|family| {
            std::fs::read_dir(family.expect("entry").path())
                .into_iter()
                .flatten()
        })
        .flat_map(|instance| {
            std::fs::read_dir(instance.expect("entry").path())
                .into_iter()
                .flatten()
        })
        .map(|f| f.expect("entry").path().display().to_string())
        .filter(|p| p.ends_with("_crop.png"))
        .collect();
    let mut args = vec!["classify", "--json"];
    args.extend(crops.iter().map(String::as_str));
    let (code, out, err) = twinpick(&args);
    assert_eq!(code, 0, "{err}");
    let rows: Vec<serde_json::Value> = serde_json::from_str(&out).expect("json");
    let right = rows
        .iter()
        .filter(|r| {
            let crop = r["crop"].as_str().unwrap_or_default();
            crop.contains(&format!("/{}/", r["label"].as_str().unwrap_or("?")))
        })
        .count();
    assert_eq!(rows.len(), 110);
    assert!(right >= 99, "the shipped model got {right} of 110 right");

    let model = dir.path().join("model");
    let model_s = model.to_str().expect("utf-8");
    let (code, out, err) = twinpick(&[
        "train",
        data_s,
        "--out",
        model_s,
        "--epochs",
        "1",
        "--batch-size",
        "16",
        "--test-trial",
        "1",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("trained on 88 crops of 11 classes"), "{out}");
    for file in [
        "model.json",
        "model.bpk",
        "train.json",
        "metrics.csv",
        "checkpoints/progress.json",
    ] {
        assert!(model.join(file).is_file(), "{file}");
    }
    let metrics = std::fs::read_to_string(model.join("metrics.csv")).expect("csv");
    assert_eq!(
        metrics.lines().count(),
        4,
        "header and one row per stage\n{metrics}"
    );

    let (code, out, err) = twinpick(&["eval", data_s, "--model", model_s, "--trials", "2"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("2 trials, held-out accuracy"), "{out}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(model.join("eval/eval.json")).expect("eval"))
            .expect("json");
    assert_eq!(report["trials"].as_array().map(Vec::len), Some(2));
    assert!(model.join("eval/confusion_fused.png").is_file());
    let confusion = std::fs::read_to_string(model.join("eval/confusion_fused.csv")).expect("csv");
    assert_eq!(confusion.lines().count(), 12);
    assert!(out.contains("by video (the twin's sets"), "{out}");
    let by_video = std::fs::read_to_string(model.join("eval/by_video.csv")).expect("csv");
    assert!(
        by_video.starts_with("video,holds,samples,rgb,depth,fused\n")
            && by_video.contains("\n4,any (no upright),"),
        "{by_video}"
    );
    assert_eq!(
        report["by_video"].as_array().map(Vec::len),
        Some(by_video.lines().count() - 1)
    );

    // A model file that says it takes other crops is refused by name.
    let meta_path = model.join("model.json");
    let meta = std::fs::read_to_string(&meta_path).expect("meta");
    std::fs::write(
        &meta_path,
        meta.replace("\"input_size\": 64", "\"input_size\": 32"),
    )
    .expect("write");
    let (code, _, err) = twinpick(&[
        "classify",
        "--model",
        model_s,
        data.join("apple/apple_1/apple_1_4_1_crop.png")
            .to_str()
            .expect("utf-8"),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("input_size") && err.contains("model.json"),
        "{err}"
    );
}
