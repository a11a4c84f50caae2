//! The shipped object families: every category the classifier will learn, five or more
//! instances each, all valid, each with a closed render mesh and a collider that matches it.

use twinpick_sim::objects::{Catalog, LidKind};

const FAMILIES: [&str; 11] = [
    "water_bottle",
    "coffee_mug",
    "soda_can",
    "food_can",
    "bowl",
    "ball",
    "apple",
    "orange",
    "lemon",
    "cereal_box",
    "banana",
];

#[test]
fn every_family_has_five_distinct_instances() {
    let catalog = Catalog::load(&Catalog::default_dir()).expect("loads");
    for name in FAMILIES {
        let family = catalog.family(name).expect("shipped");
        assert!(family.spec.instances.len() >= 5, "{name}");
        let shapes: Vec<String> = family
            .spec
            .instances
            .iter()
            .map(|i| format!("{:?}", i.shape))
            .collect();
        let masses: Vec<u64> = family
            .spec
            .instances
            .iter()
            .map(|i| i.mass_kg.to_bits())
            .collect();
        for (k, s) in shapes.iter().enumerate() {
            assert!(
                !shapes[..k].contains(s),
                "{name}: two instances share a shape"
            );
        }
        assert!(
            masses.iter().any(|m| *m != masses[0]),
            "{name}: masses all equal"
        );
        for instance in &family.spec.instances {
            let model = catalog.model(name, &instance.name).expect("model");
            let mesh = model.mesh();
            assert!(
                mesh.signed_volume() > 0.0 && !mesh.triangles.is_empty(),
                "{}",
                instance.name
            );
            assert!(!model.parts.is_empty());
        }
    }
}

#[test]
fn a_bad_family_file_names_the_file_and_the_key() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("mug.toml");
    std::fs::write(
        &path,
        "family = \"mug\"\nfriction = 0.5\n[[instance]]\nname = \"m1\"\nmass_kg = -0.3\n\
         shape = { kind = \"cylinder\", radius_m = 0.04, height_m = 0.1 }\n\
         appearance = { colour = [0.5, 0.5, 0.5] }\n",
    )
    .expect("write");
    let err = Catalog::load(dir.path()).unwrap_err().to_string();
    assert!(
        err.contains("mug.toml") && err.contains("instance[0] (m1).mass_kg"),
        "{err}"
    );
    std::fs::write(
        &path,
        "family = \"mug\"\nfriction = 0.5\n[[instance]]\nname = \"m1\"\nmass_kg = 0.3\n\
         shape = { kind = \"teapot\", radius_m = 0.04 }\nappearance = { colour = [0.5, 0.5, 0.5] }\n",
    )
    .expect("write");
    let err = Catalog::load(dir.path()).unwrap_err().to_string();
    assert!(err.contains("mug.toml") && err.contains("teapot"), "{err}");
}

#[test]
fn lids_stems_and_caps_belong_on_their_shapes_and_gloss_in_the_unit_interval() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("can.toml");
    let write = |shape: &str, appearance: &str| {
        std::fs::write(
            &path,
            format!(
                "family = \"can\"\nfriction = 0.4\n[[instance]]\nname = \"c1\"\nmass_kg = 0.3\n\
                 shape = {shape}\nappearance = {appearance}\n"
            ),
        )
        .expect("write");
    };
    let cylinder = "{ kind = \"cylinder\", radius_m = 0.033, height_m = 0.12 }";
    let lid = "lid = { colour = [0.8, 0.8, 0.8], kind = \"pull_tab\" }";
    write(
        cylinder,
        &format!("{{ colour = [0.8, 0.1, 0.1], gloss = 0.5, {lid} }}"),
    );
    let catalog = Catalog::load(dir.path()).expect("a lidded can loads");
    let look = &catalog.family("can").expect("can").spec.instances[0].appearance;
    assert_eq!(look.gloss, 0.5);
    assert_eq!(look.lid.as_ref().map(|l| l.kind), Some(LidKind::PullTab));

    write(
        "{ kind = \"sphere\", radius_m = 0.03 }",
        &format!("{{ colour = [0.8, 0.1, 0.1], {lid} }}"),
    );
    let err = Catalog::load(dir.path()).unwrap_err().to_string();
    assert!(
        err.contains("can.toml") && err.contains("instance[0] (c1).appearance.lid"),
        "{err}"
    );
    write(
        cylinder,
        "{ colour = [0.8, 0.1, 0.1], stem = { colour = [0.3, 0.2, 0.1], radius_m = 0.003 } }",
    );
    let err = Catalog::load(dir.path()).unwrap_err().to_string();
    assert!(err.contains("instance[0] (c1).appearance.stem"), "{err}");
    write(
        cylinder,
        "{ colour = [0.8, 0.1, 0.1], cap = { colour = [0.1, 0.1, 0.8], height_m = 0.02 } }",
    );
    let err = Catalog::load(dir.path()).unwrap_err().to_string();
    assert!(err.contains("instance[0] (c1).appearance.cap"), "{err}");
    write(
        "{ kind = \"bottle\", radius_m = 0.033, height_m = 0.2, neck_radius_m = 0.013, \
         neck_height_m = 0.03, shoulder_height_m = 0.04 }",
        "{ colour = [0.8, 0.9, 0.9], cap = { colour = [0.1, 0.1, 0.8], height_m = 0.05 } }",
    );
    let err = Catalog::load(dir.path()).unwrap_err().to_string();
    assert!(
        err.contains("appearance.cap.height_m") && err.contains("0.03"),
        "{err}"
    );
    write(cylinder, "{ colour = [0.8, 0.1, 0.1], gloss = 1.5 }");
    let err = Catalog::load(dir.path()).unwrap_err().to_string();
    assert!(
        err.contains("appearance.gloss") && err.contains("1.5"),
        "{err}"
    );
    write(
        cylinder,
        "{ colour = [0.8, 0.1, 0.1], lid = { colour = [0.8, 0.8, 0.8], kind = \"crimped\" } }",
    );
    let err = Catalog::load(dir.path()).unwrap_err().to_string();
    assert!(err.contains("can.toml") && err.contains("crimped"), "{err}");
}

#[test]
fn an_unknown_instance_in_a_scene_is_named_with_the_known_ones() {
    let scene = twinpick_sim::Scene::from_toml(
        "[[object]]\nfamily = \"ball\"\ninstance = \"ball_9\"\nxy_m = [0.7, 0.0]\n",
        std::path::Path::new("s.toml"),
    )
    .expect("parses");
    let err = twinpick_sim::World::new(scene).unwrap_err().to_string();
    assert!(
        err.contains("object[0]") && err.contains("ball_9") && err.contains("ball_1"),
        "{err}"
    );
}
