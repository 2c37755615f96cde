//! Training, checkpoints, resume and the four generation tasks on tiny configs.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test and bench code: a failed step is the failure

use hierrel_model::generate::{generate, Request, SamplerChoice, Task};
use hierrel_model::model::{LayoutModel, ModelError};
use hierrel_model::train::{read_log, StepLog, TrainConfig, Trainer};
use hierrel_scene::{FloorPlan, RoomType};
use std::path::{Path, PathBuf};
use tch::Device;

fn tiny(name: &str, steps: u64, floor: bool, extra: &str) -> String {
    format!(
        r#"
name = "{name}"
[data]
room = "bedroom"
synth_count = 24
synth_seed = 3
[model]
floor_conditioned = {floor}
diffusion_steps = 50
[model.denoiser]
part_dim = 16
base = 16
mults = [1]
blocks = 1
heads = 2
embed = 16
groups = 4
[train]
steps = {steps}
batch = 4
lr = 1e-3
seed = 7
checkpoint_every = 2
threads = 1
ema_decay = 0.9
[losses]
o2r = 0.025
o2o = 0.05
c2c = 0.04
res = 16
{extra}
"#
    )
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hierrel-train-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("tmp");
    d
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write");
    p
}

fn weights(m: &LayoutModel) -> Vec<f32> {
    let mut v: Vec<(String, tch::Tensor)> = m.vs.variables().into_iter().collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v.iter().flat_map(|(_, t)| Vec::<f32>::try_from(t.flatten(0, -1)).expect("values")).collect()
}

#[test]
fn interrupted_training_resumes_to_the_same_weights_and_log() {
    let d = tmp("resume");
    let full = write(&d, "full.toml", &tiny("t", 6, false, ""));
    let mut a = Trainer::open(&full, &d.join("a"), false, Device::Cpu).expect("open a");
    a.run(|_| {}).expect("run a");
    // Run b: killed while step 3 is being reported (checkpoint at 2; step 3 logged
    // but lost), then resumed.
    let mut b = Trainer::open(&full, &d.join("b"), false, Device::Cpu).expect("open b");
    let killed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        b.run(|r| {
            assert!(r.loss.is_finite() && r.diffusion > 0.0 && r.o2r > 0.0 && r.o2o > 0.0 && r.c2c > 0.0, "{r:?}");
            assert!(r.loss > r.diffusion, "the weighted triplet losses are part of the total: {r:?}");
            if r.step == 3 {
                panic!("killed");
            }
        })
    }));
    assert!(killed.is_err());
    assert_eq!(read_log(&d.join("b/log.jsonl")).expect("log").len(), 3);
    drop(b);
    // A folder with a checkpoint is not overwritten without --resume.
    let e = Trainer::open(&full, &d.join("b"), false, Device::Cpu).err().expect("refused");
    assert!(e.to_string().contains("--resume"), "{e}");
    // A changed configuration is refused on resume.
    let other = write(&d, "other.toml", &tiny("t", 6, false, "").replace("lr = 1e-3", "lr = 5e-4"));
    let e = Trainer::open(&other, &d.join("b"), true, Device::Cpu).err().expect("refused");
    assert!(e.to_string().contains("differs"), "{e}");
    // When to save and how many threads may change: they do not shape the trajectory.
    let threads = write(&d, "threads.toml", &tiny("t", 6, false, "").replace("threads = 1", "threads = 2"));
    drop(Trainer::open(&threads, &d.join("b"), true, Device::Cpu).expect("resume on more threads"));
    let bookkeeping = write(
        &d,
        "bookkeeping.toml",
        &tiny("t", 6, false, "").replace("checkpoint_every = 2", "checkpoint_every = 3\nsnapshots = [6]"),
    );
    let mut b = Trainer::open(&bookkeeping, &d.join("b"), true, Device::Cpu).expect("resume b");
    assert_eq!(b.step, 2);
    b.run(|_| {}).expect("run b");
    assert_eq!(weights(&a.model), weights(&b.model), "resumed weights differ from the uninterrupted run");
    let (la, lb) = (read_log(&d.join("a/log.jsonl")).expect("log"), read_log(&d.join("b/log.jsonl")).expect("log"));
    assert_eq!(la.iter().map(|r| r.step).collect::<Vec<_>>(), (1..=6).collect::<Vec<_>>());
    assert_eq!(lb.iter().map(|r| r.step).collect::<Vec<_>>(), (1..=6).collect::<Vec<_>>());
    for (x, y) in la.iter().zip(&lb) {
        assert_eq!(x.loss, y.loss, "step {}", x.step);
    }
    assert!(d.join("a/loss.png").is_file());
    assert!(d.join("b/snapshots/step-0000006/model.json").is_file(), "the snapshot the resume added");
    // The checkpoint loads as a model (run folder or checkpoint folder) with its card;
    // its weights are the EMA of the training weights, not the training weights.
    let m = LayoutModel::load(&d.join("a"), Device::Cpu).expect("load");
    assert_eq!(m.card.step, 6);
    assert_eq!(weights(&LayoutModel::load(&d.join("b"), Device::Cpu).expect("load b")), weights(&m));
    assert_ne!(weights(&m), weights(&a.model), "the EMA equals the training weights");
    assert!(d.join("a/checkpoint/training_weights.safetensors").is_file());
    // Float16 packing loads back within half precision.
    m.save(&d.join("packed"), true).expect("pack");
    let p = LayoutModel::load(&d.join("packed"), Device::Cpu).expect("load packed");
    let err = weights(&p).iter().zip(weights(&m)).map(|(x, y)| (x - y).abs() / (1.0 + y.abs())).fold(0.0, f32::max);
    assert!(err < 1e-3, "{err}");
}

#[test]
fn compact_checkpoints_resume_close_and_snapshots_are_kept() {
    let d = tmp("compact");
    let extra_train = "ema_decay = 0.9\nsnapshots = [2, 5]\ncompact_checkpoints = true";
    let full = write(&d, "c.toml", &tiny("t", 6, false, "").replace("ema_decay = 0.9", extra_train));
    let mut a = Trainer::open(&full, &d.join("a"), false, Device::Cpu).expect("open a");
    a.run(|_| {}).expect("run a");
    let mut b = Trainer::open(&full, &d.join("b"), false, Device::Cpu).expect("open b");
    let killed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        b.run(|r| {
            if r.step == 3 {
                panic!("killed");
            }
        })
    }));
    assert!(killed.is_err());
    drop(b);
    let mut b = Trainer::open(&full, &d.join("b"), true, Device::Cpu).expect("resume b");
    b.run(|_| {}).expect("run b");
    // The training weights resume exactly; Adam's moments were rounded to bfloat16,
    // so the resumed weights are close, not equal.
    let (wa, wb) = (weights(&a.model), weights(&b.model));
    let err = wa.iter().zip(&wb).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max);
    assert!(err < 1e-3, "{err}");
    // The compact sampling weights and moments are half the size of float32 ones.
    let size = |p: &str| std::fs::metadata(d.join(p)).expect("file").len();
    let (model, raw, opt) = (
        size("a/checkpoint/model.safetensors"),
        size("a/checkpoint/training_weights.safetensors"),
        size("a/checkpoint/optimizer.safetensors"),
    );
    assert!(model * 10 < raw * 6 && opt * 10 < raw * 12, "{model} {raw} {opt}");
    for step in [2, 5] {
        let snap = d.join(format!("a/snapshots/step-{step:07}"));
        let m = LayoutModel::load(&snap, Device::Cpu).expect("snapshot loads");
        assert_eq!(m.card.step, step);
    }
    assert!(!d.join("a/snapshots/step-0000006").exists());
}

#[test]
fn without_an_ema_the_checkpoint_holds_the_training_weights() {
    let d = tmp("noema");
    let cfg = write(&d, "c.toml", &tiny("t", 4, false, "").replace("ema_decay = 0.9", "ema_decay = 0.0"));
    let mut a = Trainer::open(&cfg, &d.join("a"), false, Device::Cpu).expect("open");
    a.run(|_| {}).expect("run");
    assert_eq!(weights(&LayoutModel::load(&d.join("a"), Device::Cpu).expect("load")), weights(&a.model));
    assert!(!d.join("a/checkpoint/training_weights.safetensors").exists());
    let bad = write(&d, "bad.toml", &tiny("t", 4, false, "").replace("ema_decay = 0.9", "ema_decay = 1.5"));
    let e = TrainConfig::load(&bad).expect_err("refused");
    assert!(e.to_string().contains("train.ema_decay") && e.to_string().contains("bad.toml"), "{e}");
}

/// The clipped-SNR weighting reweights the diffusion loss of the very same step (same rooms, steps and
/// noise) and trains: finite losses, and a different first loss from the unweighted run.
#[test]
fn snr_weighting_trains_and_changes_the_loss() {
    let d = tmp("minsnr");
    let plain = first_diffusion_loss(&d, "plain", "", "");
    let weighted = first_diffusion_loss(&d, "weighted", "", "snr_weight_clip = [0.0, 5.0]");
    assert!((plain - weighted).abs() > 1e-6 * plain, "{plain} {weighted}");
}

/// `train.position_jitter_m` trains an x0 run (finite losses) and changes its step: the
/// network reads a jittered input against the same clean target.
#[test]
fn position_jitter_trains_an_x0_run_and_changes_its_step() {
    let d = tmp("jitter");
    let x0 = "prediction = \"x0\"";
    let plain = first_diffusion_loss(&d, "plain", x0, "");
    let jittered = first_diffusion_loss(&d, "jittered", x0, "position_jitter_m = 0.1");
    assert!((plain - jittered).abs() > 1e-6 * plain, "{plain} {jittered}");
}

/// Three steps of a tiny run with `model` and `train` lines added to those sections:
/// the losses are finite and positive; returns the first step's diffusion loss.
fn first_diffusion_loss(d: &Path, name: &str, model: &str, train: &str) -> f64 {
    let text = tiny("t", 3, false, "")
        .replace("diffusion_steps = 50", &format!("diffusion_steps = 50\n{model}"))
        .replace("[train]", &format!("[train]\n{train}"));
    let cfg = write(d, &format!("{name}.toml"), &text);
    let mut a = Trainer::open(&cfg, &d.join(name), false, Device::Cpu).expect("open");
    let logs: Vec<f64> = (0..3).map(|_| a.train_step().diffusion).collect();
    assert!(logs.iter().all(|l| l.is_finite() && *l > 0.0), "{name}: {logs:?}");
    logs[0]
}

/// `losses.epsilon_balance` leaves an ε-prediction run's step exactly as it was and
/// reweights an x0 run's triplet terms (`ᾱ_t` → `1 − ᾱ_t`), its diffusion loss untouched.
#[test]
fn epsilon_balance_is_the_identity_under_epsilon_and_reweights_x0_triplets() {
    let d = tmp("epsbal");
    let step = |name: &str, prediction: &str, balance: bool| {
        let text = tiny("t", 2, false, &format!("alpha_bar_weight = true\nepsilon_balance = {balance}"))
            .replace("diffusion_steps = 50", &format!("diffusion_steps = 50\nprediction = \"{prediction}\""));
        let cfg = write(&d, &format!("{name}.toml"), &text);
        let mut a = Trainer::open(&cfg, &d.join(name), false, Device::Cpu).expect("open");
        a.train_step()
    };
    let (e0, e1) = (step("e0", "epsilon", false), step("e1", "epsilon", true));
    assert_eq!((e0.loss, e0.o2r, e0.o2o, e0.c2c), (e1.loss, e1.o2r, e1.o2o, e1.c2c));
    let (x0, x1) = (step("x0", "x0", false), step("x1", "x0", true));
    assert_eq!(x0.diffusion, x1.diffusion);
    assert!(x0.o2o > 0.0 && (x0.o2o - x1.o2o).abs() > 1e-6 * x0.o2o, "{} {}", x0.o2o, x1.o2o);
}

/// One training step of a tiny floor-conditioned run with both box terms on (box-IoU and
/// out-of-floor 0.5, `ᾱ_t`-weighted), predicting `prediction`, with `switch` added to
/// its `[losses]`.
fn box_terms_step(d: &Path, name: &str, prediction: &str, switch: &str) -> StepLog {
    let extra = format!("alpha_bar_weight = true\ncollision = 0.5\nfloor = 0.5\n{switch}");
    let text = tiny("t", 2, true, &extra)
        .replace("diffusion_steps = 50", &format!("diffusion_steps = 50\nprediction = \"{prediction}\""));
    let cfg = write(d, &format!("{name}.toml"), &text);
    let mut a = Trainer::open(&cfg, &d.join(name), false, Device::Cpu).expect("open");
    a.train_step()
}

/// `losses.epsilon_balance_box_terms` leaves an ε-prediction run's step exactly as it
/// was and reweights an x0 run's box-IoU and out-of-floor terms (`ᾱ_t` → `1 − ᾱ_t`), its diffusion loss
/// and triplet terms untouched.
#[test]
fn epsilon_balance_box_terms_reweights_only_the_box_terms_of_x0() {
    let d = tmp("epsbox");
    let step = |name: &str, prediction: &str, balance: bool| {
        box_terms_step(&d, name, prediction, &format!("epsilon_balance_box_terms = {balance}"))
    };
    let (e0, e1) = (step("e0", "epsilon", false), step("e1", "epsilon", true));
    assert_eq!((e0.loss, e0.collision, e0.floor), (e1.loss, e1.collision, e1.floor));
    let (x0, x1) = (step("x0", "x0", false), step("x1", "x0", true));
    assert_eq!((x0.diffusion, x0.o2r, x0.o2o, x0.c2c), (x1.diffusion, x1.o2r, x1.o2o, x1.c2c));
    assert!(x0.collision > 0.0 && (x0.collision - x1.collision).abs() > 1e-6 * x0.collision, "{x0:?} {x1:?}");
    assert!(x0.floor > 0.0 && (x0.floor - x1.floor).abs() > 1e-6 * x0.floor, "{x0:?} {x1:?}");
}

/// `losses.epsilon_balance_floor` reweights an x0 run's out-of-floor term exactly as
/// `epsilon_balance_box_terms` does and leaves its box-IoU term (and everything else) as
/// written; under ε it is the identity.
#[test]
fn epsilon_balance_floor_reweights_only_the_out_of_floor_term() {
    let d = tmp("epsfloor");
    let step = |name: &str, prediction: &str, switch: &str| box_terms_step(&d, name, prediction, switch);
    let (e0, e1) = (step("e0", "epsilon", ""), step("e1", "epsilon", "epsilon_balance_floor = true"));
    assert_eq!((e0.loss, e0.collision, e0.floor), (e1.loss, e1.collision, e1.floor));
    let x0 = step("x0", "x0", "");
    let xf = step("xf", "x0", "epsilon_balance_floor = true");
    let xb = step("xb", "x0", "epsilon_balance_box_terms = true");
    assert_eq!(
        (x0.diffusion, x0.o2r, x0.o2o, x0.c2c, x0.collision),
        (xf.diffusion, xf.o2r, xf.o2o, xf.c2c, xf.collision)
    );
    assert!(x0.floor > 0.0 && (x0.floor - xf.floor).abs() > 1e-6 * x0.floor, "{x0:?} {xf:?}");
    assert_eq!(xf.floor, xb.floor);
    assert!((x0.collision - xb.collision).abs() > 1e-6 * x0.collision, "{x0:?} {xb:?}");
}

/// `losses.wall` adds the wall-contact term to a floor run's step (logged in metres,
/// weighted, every other term as it was); its `ᾱ_t` power lowers it; off, it logs 0.
#[test]
fn wall_term_adds_to_a_floor_runs_step_and_leaves_the_rest() {
    let d = tmp("wall");
    let step = |name: &str, switch: &str| box_terms_step(&d, name, "x0", switch);
    let (off, on, high) =
        (step("off", ""), step("on", "wall = 0.5"), step("high", "wall = 0.5\nwall_alpha_bar_power = 4"));
    assert_eq!(off.wall, 0.0);
    assert!(on.wall > 0.0 && on.wall.is_finite(), "{on:?}");
    assert_eq!(
        (off.diffusion, off.o2r, off.o2o, off.c2c, off.collision, off.floor),
        (on.diffusion, on.o2r, on.o2o, on.c2c, on.collision, on.floor)
    );
    assert!((on.loss - off.loss - 0.5 * on.wall).abs() < 1e-6 * on.loss, "{off:?} {on:?}");
    assert!(high.wall < on.wall, "{high:?} {on:?}");
}

#[test]
fn bad_configurations_and_model_folders_are_named() {
    let d = tmp("bad");
    let cases = [
        (tiny("t", 2, false, "").replace("lr = 1e-3", "lr = -1"), "train.lr"),
        (tiny("t", 2, false, "").replace("batch = 4", "batch = 0"), "train.batch"),
        (tiny("t", 2, false, "").replace("room = \"bedroom\"", "room = \"kitchen\""), "kitchen"),
        (tiny("t", 2, false, "bogus = 1"), "bogus"),
        (tiny("t", 2, false, "form = \"l2\""), "form"),
        (tiny("t", 2, false, "floor = 0.1"), "losses.floor"),
        (tiny("t", 2, true, "floor = 0.1\nfloor_alpha_bar_power = 0.5"), "losses.floor_alpha_bar_power"),
        (tiny("t", 2, false, "wall = 0.5"), "losses.wall"),
        (tiny("t", 2, true, "wall = 0.5\nwall_alpha_bar_power = 0.5"), "losses.wall_alpha_bar_power"),
        (tiny("t", 2, true, "wall = -1"), "losses"),
        (tiny("t", 2, false, "alpha_bar_weight = true\nalpha_bar_power = 0"), "losses.alpha_bar_power"),
        (tiny("t", 2, false, "alpha_bar_power = 3"), "alpha_bar_weight"),
        (tiny("t", 2, false, "epsilon_balance_box_terms = true"), "losses.epsilon_balance_box_terms"),
        (tiny("t", 2, true, "collision = 0.5\nepsilon_balance_floor = true"), "losses.epsilon_balance_floor"),
        (
            tiny("t", 2, true, "floor = 0.5\nepsilon_balance_floor = true\nepsilon_balance_box_terms = true"),
            "losses.epsilon_balance_floor",
        ),
        (tiny("t", 2, false, "").replace("res = 16", "res = 100000"), "losses.res"),
        (tiny("t", 2, false, "sigma_ndc = nan"), "losses.sigma_ndc"),
        (tiny("t", 2, false, "").replace("[train]", "[train]\ngrad_clip = -1.0"), "train.grad_clip"),
        (tiny("t", 2, false, "").replace("[train]", "[train]\nsnr_weight_clip = [2.0, 1.0]"), "train.snr_weight_clip"),
        (tiny("t", 2, false, "").replace("[train]", "[train]\nposition_jitter_m = -0.1"), "train.position_jitter_m"),
        // Under ε the target would absorb the jitter: refused, naming the prediction.
        (tiny("t", 2, false, "").replace("[train]", "[train]\nposition_jitter_m = 0.1"), "model.prediction = \"x0\""),
        (tiny("t", 2, false, "").replace("[model]", "[model]\nslots = 65"), "model.slots"),
        // Data scales belong to EDM; balancing a term against EDM's per-channel loss needs a clip.
        (tiny("t", 2, false, "").replace("[model]", "[model]\nsigma_data = [0.5]"), "model.sigma_data"),
        (tiny("t", 2, false, "").replace("[model]", "[model]\nedm_parts = [\"angle\"]"), "model.edm_parts"),
        (
            tiny("t", 2, false, "").replace("[model]", "[model]\nprediction = \"edm\"\nedm_parts = []"),
            "model.edm_parts",
        ),
        (tiny("t", 2, false, "").replace("[model]", "[model]\nprediction = \"edm\"\nedm_parts = [\"yaw\"]"), "yaw"),
        (
            tiny("t", 2, false, "epsilon_balance = true").replace("[model]", "[model]\nprediction = \"edm\""),
            "train.snr_weight_clip",
        ),
    ];
    for (text, needle) in cases {
        let p = write(&d, "bad.toml", &text);
        let e = TrainConfig::load(&p).err().unwrap_or_else(|| panic!("accepted: {needle}"));
        let msg = e.to_string();
        assert!(msg.contains("bad.toml") && msg.contains(needle), "{needle}: {msg}");
    }
    let e = LayoutModel::load(&d, Device::Cpu).err().expect("not a model");
    assert!(e.to_string().contains("model.json"), "{e}");
    std::fs::create_dir_all(d.join("m")).expect("dir");
    std::fs::write(d.join("m/model.json"), "{\"format\": \"hierrel.model\"}").expect("write");
    let e = LayoutModel::load(&d.join("m"), Device::Cpu).err().expect("bad card");
    assert!(matches!(e, ModelError::File { .. }) && e.to_string().contains("model.json"), "{e}");
}

/// One synthetic bedroom whose objects the tasks are given.
fn given_room() -> hierrel_scene::Scene {
    hierrel_data::synth::synthesize(
        &hierrel_data::synth::SynthConfig { room: RoomType::Bedroom, count: 1, seed: 9, test_fraction: 0.0 },
        &hierrel_data::future::shipped_extent_table().expect("table"),
    )
    .expect("synth")
    .scenes
    .remove(0)
}

fn trained(d: &Path, name: &str, floor: bool) -> LayoutModel {
    let extra =
        if floor { "iou = \"exact\"\ncollision = 0.1\nfloor = 0.1" } else { "iou = \"exact\"\ncollision = 0.1" };
    let cfg = write(d, &format!("{name}.toml"), &tiny(name, 4, floor, extra));
    let mut t = Trainer::open(&cfg, &d.join(name), false, Device::Cpu).expect("open");
    t.run(|r| assert!(r.collision >= 0.0 && r.floor >= 0.0 && r.floor.is_finite() && (r.floor > 0.0) == floor))
        .expect("run");
    LayoutModel::load(&d.join(name), Device::Cpu).expect("load")
}

#[test]
fn the_four_tasks() {
    let d = tmp("tasks");
    let m = trained(&d, "u", false);
    let req = Request { count: 3, seed: 11, sampler: SamplerChoice::Ddim { steps: 8, eta: 0.0 }, ..Default::default() };
    let a = generate(&m, &req, |_, _| {}).expect("generate");
    assert_eq!(a.len(), 3);
    for s in &a {
        assert_eq!(s.room_type, RoomType::Bedroom);
        assert!(s.objects.len() <= 12);
        s.validate().expect("valid scene");
    }
    // Deterministic by seed, and room i does not depend on the batch it was drawn in
    // (to float precision: 0.1 mm raw; guidance's Polyak steps divide by squared
    // gradients, so batched float rounding may grow to a fraction of a millimetre).
    // The settle step is left out here: its discrete choice among candidate moves
    // can flip on a float's difference in an untrained model's heap of objects.
    let guided_only = hierrel_model::guidance::GuidanceConfig { settle: Some(false), ..Default::default() };
    for (g, tol) in [(hierrel_model::guidance::GuidanceConfig::none(), 1e-4), (guided_only, 1e-3)] {
        let a = generate(&m, &Request { guidance: g.clone(), ..req.clone() }, |_, _| {}).expect("generate");
        let b = generate(&m, &Request { batch: 1, guidance: g, ..req.clone() }, |_, _| {}).expect("generate");
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.objects.len(), y.objects.len());
            for (o, p) in x.objects.iter().zip(&y.objects) {
                assert_eq!(o.class, p.class);
                assert!(
                    (o.position[0] - p.position[0]).abs() < tol,
                    "{} vs {} (tolerance {tol})",
                    o.position[0],
                    p.position[0]
                );
            }
        }
    }
    let later = generate(&m, &Request { count: 1, seed: 12, ..req.clone() }, |_, _| {}).expect("generate");
    assert_eq!(later[0].objects.len(), a[1].objects.len());
    let ddpm = generate(&m, &Request { count: 1, sampler: SamplerChoice::Ddpm, ..req.clone() }, |_, _| {});
    assert_eq!(ddpm.expect("ddpm").len(), 1);
    // Rearrangement keeps classes, sizes and features and the object count.
    let given = given_room();
    let r = generate(&m, &Request { task: Task::Rearrange(given.objects.clone()), ..req.clone() }, |_, _| {})
        .expect("rearrange");
    for s in &r {
        assert_eq!(s.objects.len(), given.objects.len());
        for (o, g) in s.objects.iter().zip(&given.objects) {
            assert_eq!((&o.class, o.size, o.feature), (&g.class, g.size, g.feature));
        }
    }
    // Completion keeps the given objects exactly, in the order given (the slots hold
    // them in the canonical order: given smallest first here), and may add more.
    let mut keep: Vec<_> = given.objects.iter().take(3).cloned().collect();
    keep.sort_by(|a, b| (a.size[0] * a.size[2]).total_cmp(&(b.size[0] * b.size[2])));
    let c = generate(&m, &Request { task: Task::Complete(keep.clone()), ..req.clone() }, |_, _| {}).expect("complete");
    for s in &c {
        assert_eq!(&s.objects[..3], &keep[..]);
    }
    let r = generate(&m, &Request { task: Task::Rearrange(keep.clone()), ..req.clone() }, |_, _| {}).expect("re");
    for s in &r {
        let classes: Vec<&String> = s.objects.iter().map(|o| &o.class).collect();
        assert_eq!(classes, keep.iter().map(|o| &o.class).collect::<Vec<_>>());
    }
    // Errors: no objects, too many, unknown class, floor for an unconditional model.
    let bad = |task: Task, floors: Vec<FloorPlan>| {
        generate(&m, &Request { task, floors, ..req.clone() }, |_, _| {}).expect_err("refused").to_string()
    };
    assert!(bad(Task::Complete(vec![]), vec![]).contains("at least one"));
    assert!(bad(Task::Rearrange(vec![given.objects[0].clone(); 13]), vec![]).contains("at most 12"));
    let mut odd = given.objects[0].clone();
    odd.class = "piano".into();
    assert!(bad(Task::Complete(vec![odd]), vec![]).contains("piano"));
    assert!(bad(Task::Unconditional, vec![given.floor.clone()]).contains("unconditional"));
    // Floor-conditioned: requires a floor, uses it as the room's floor (an L works).
    let f = trained(&d, "f", true);
    assert!(generate(&f, &req, |_, _| {}).expect_err("needs floor").to_string().contains("floor-conditioned"));
    let l = FloorPlan::l_shape(2.0);
    let g = generate(&f, &Request { floors: vec![l.clone(), given.floor.clone()], ..req.clone() }, |_, _| {})
        .expect("floor-conditioned");
    assert_eq!(g[0].floor, l);
    // This build's floor models are version 4: they read the walls from the outline.
    let text = std::fs::read_to_string(d.join("f/checkpoint/model.json")).expect("card");
    assert!(text.contains("\"version\": 4"), "{text}");
    assert!(f.encoding().floor_walls_exact && !f.card.model.floor_back_edges);
    assert!(!text.contains("floor_back_edges"), "off: not written, so older builds read the card");
    // With model.floor_back_edges the encoder reads each slot's back edge to its wall
    // too: more inputs, a model that trains and generates, and a floor warm start from
    // a model without them is refused.
    let backs = tiny("fb", 2, true, "")
        .replace("floor_conditioned = true", "floor_conditioned = true\nfloor_back_edges = true");
    let mut tb = Trainer::open(&write(&d, "fb.toml", &backs), &d.join("fb"), false, Device::Cpu).expect("open");
    tb.run(|_| {}).expect("train");
    let fb = LayoutModel::load(&d.join("fb"), Device::Cpu).expect("load");
    assert!(fb.card.model.floor_back_edges && fb.card.parameters > f.card.parameters);
    generate(&fb, &Request { floors: vec![l.clone()], ..req.clone() }, |_, _| {}).expect("back edges generate");
    let warm = backs.replace("name = \"fb\"", "name = \"wb\"").replace("threads = 1", "threads = 1\ninit_from = \"f\"");
    let e = Trainer::open(&write(&d, "wb.toml", &warm), &d.join("wb"), false, Device::Cpu).err().expect("refused");
    assert!(e.to_string().contains("floor_back_edges"), "{e}");
    let flat = tiny("ub", 2, false, "").replace("[model]", "[model]\nfloor_back_edges = true");
    let e = Trainer::open(&write(&d, "ub.toml", &flat), &d.join("ub"), false, Device::Cpu).err().expect("refused");
    assert!(e.to_string().contains("model.floor_back_edges"), "{e}");
    // A version-3 floor model (walls from the mask's cells) loads and samples as it
    // was trained.
    let old = LayoutModel::new_of_version("v3", f.card.room_type, f.card.bounds.clone(), &f.card.model, Device::Cpu, 3)
        .expect("version-3 model");
    old.save(&d.join("old"), false).expect("save");
    let v3 = LayoutModel::load(&d.join("old"), Device::Cpu).expect("version-3 model loads");
    assert!(!v3.encoding().floor_walls_exact && v3.encoding().floor_under_x0);
    generate(&v3, &Request { floors: vec![l.clone()], ..req.clone() }, |_, _| {}).expect("version-3 generates");
    // Its floor encoder reads the floor otherwise, so a version-4 floor run may not
    // warm-start from it.
    let warm = tiny("wf", 2, true, "").replace("threads = 1", "threads = 1\ninit_from = \"old\"");
    let e = Trainer::open(&write(&d, "wf.toml", &warm), &d.join("wf"), false, Device::Cpu).err().expect("refused");
    assert!(e.to_string().contains("read the floor differently"), "{e}");
    // A version-1 floor model (global floor vector only) is refused with a reason.
    let text = std::fs::read_to_string(d.join("old/model.json")).expect("card");
    assert!(text.contains("\"version\": 3"));
    std::fs::write(d.join("old/model.json"), text.replace("\"version\": 3", "\"version\": 1")).expect("write");
    let e = LayoutModel::load(&d.join("old"), Device::Cpu).err().expect("old floor model");
    assert!(e.to_string().contains("version") && e.to_string().contains("retrain"), "{e}");
    // A version-2 model loads with the numbers it was trained on: 0/1 classes, x̄0
    // clamped to ±3, the floor read under x_t; version 3 reads ±1 classes.
    std::fs::write(d.join("old/model.json"), text.replace("\"version\": 3", "\"version\": 2")).expect("write");
    let v2 = LayoutModel::load(&d.join("old"), Device::Cpu).expect("version-2 model");
    assert_eq!(v2.layout.classes, hierrel_data::dataset::ClassCode::Binary);
    assert_eq!((v2.encoding().x0_clip, v2.encoding().floor_under_x0), (3.0, false));
    assert_eq!(f.layout.classes, hierrel_data::dataset::ClassCode::Signed);
    assert_eq!((f.encoding().x0_clip, f.encoding().floor_under_x0), (1.0, true));
    generate(&v2, &Request { floors: vec![l.clone()], ..req.clone() }, |_, _| {}).expect("version-2 generates");
    assert_eq!(g[1].floor, given.floor);
    assert_eq!(g[2].floor, l);
    let far = FloorPlan::from_polygon(&[
        glam::DVec2::new(40.0, 40.0),
        glam::DVec2::new(44.0, 40.0),
        glam::DVec2::new(44.0, 44.0),
    ]);
    let e = generate(&f, &Request { floors: vec![far], ..req }, |_, _| {}).expect_err("off-grid floor");
    assert!(e.to_string().contains("centred"), "{e}");
}

#[test]
fn the_alpha_bar_power_weights_the_triplet_losses_by_a_power_of_alpha_bar() {
    // Same seed: the first step draws the same rooms, timesteps and noise, so only the
    // per-room weight ᾱ_t^p differs; with ᾱ_t < 1 a higher power weights every room
    // less, while the diffusion loss of that step is the same.
    let d = tmp("abpower");
    let first = |name: &str, power: f64| {
        let text = tiny("t", 1, false, &format!("alpha_bar_weight = true\nalpha_bar_power = {power}"));
        let cfg = write(&d, &format!("{name}.toml"), &text);
        let mut t = Trainer::open(&cfg, &d.join(name), false, Device::Cpu).expect("open");
        t.run(|_| {}).expect("run");
        read_log(&d.join(name).join("log.jsonl")).expect("log").remove(0)
    };
    let (p1, p4) = (first("p1", 1.0), first("p4", 4.0));
    assert_eq!(p1.diffusion, p4.diffusion);
    for (a, b) in [(p1.o2r, p4.o2r), (p1.o2o, p4.o2o), (p1.c2c, p4.c2c)] {
        assert!(b > 0.0 && b < a, "ᾱ^4-weighted {b} not below ᾱ-weighted {a}");
    }
}

#[test]
fn guidance_and_settle_make_rooms_valid_and_none_is_raw() {
    use hierrel_model::diffusion::Ddim;
    use hierrel_model::generate::generate_reported;
    use hierrel_model::guidance::{GuidanceConfig, GuidanceMode};
    use hierrel_model::pipeline::{sample, Known, SampleSpec};
    use hierrel_scene::metrics::{collisions, out_of_floor};
    let d = tmp("guidance");
    let m = trained(&d, "u", false);
    let ddim = SamplerChoice::Ddim { steps: 8, eta: 1.0 };
    let raw_req = Request { count: 6, seed: 3, sampler: ddim, guidance: GuidanceConfig::none(), ..Default::default() };
    let raw = generate_reported(&m, &raw_req, |_, _| {}).expect("raw");
    assert!(raw.settle.is_empty());
    // `none` is exactly the plain sampler's output decoded (and squared by the axis snap,
    // which raw sampling keeps).
    let (s, dim) = (m.layout.slots as i64, m.layout.dim() as i64);
    let spec = SampleSpec {
        shape: vec![6, s, dim],
        device: Device::Cpu,
        seed: 3,
        first_room: 0,
        prediction: m.prediction(),
        x0_clip: m.encoding().x0_clip,
        known: None::<Known<'_>>,
    };
    let x = sample(&m.schedule, &Ddim { steps: 8, eta: 1.0 }, &spec, |xt, t| m.forward(xt, t, None), |_, _| {});
    let flat: Vec<f32> = Vec::<f32>::try_from(x.flatten(0, -1)).expect("values");
    for (k, row) in flat.chunks_exact((s * dim) as usize).enumerate() {
        let mut decoded = m.layout.decode(row, &m.card.bounds);
        hierrel_model::generate::snap_to_axes(&mut decoded, raw_req.guidance.axis_snap_degrees);
        assert_eq!(decoded, raw.scenes[k].objects, "room {k}");
    }
    // The default (guidance + settle) leaves no collision, and is deterministic.
    let req = Request { guidance: GuidanceConfig::default(), ..raw_req.clone() };
    let a = generate_reported(&m, &req, |_, _| {}).expect("guided");
    assert_eq!(collisions(&a.scenes).col_obj, 0.0, "{:?}", a.settle);
    assert_eq!(a.settle.len(), 6);
    let b = generate_reported(&m, &req, |_, _| {}).expect("guided");
    assert_eq!(a.scenes, b.scenes);
    // A room that is valid already (raw without collisions) moves less than 1 cm in the settle step.
    let again: Vec<_> = raw.scenes.to_vec();
    for mut s in again {
        let before = collisions(std::slice::from_ref(&s)).col_obj;
        let r = hierrel_scene::settle::settle(&mut s, &[], &Default::default());
        if before == 0.0 {
            assert!(r.max_moved_m < 0.01, "{r:?}");
        }
    }
    // Completion: the kept objects never move, guidance or not.
    let given = given_room();
    let keep: Vec<_> = given.objects.iter().take(3).cloned().collect();
    let c = generate_reported(&m, &Request { task: Task::Complete(keep.clone()), ..req.clone() }, |_, _| {})
        .expect("complete");
    for (s, r) in c.scenes.iter().zip(&c.settle) {
        assert_eq!(&s.objects[..3], &keep[..]);
        assert!(r.moved_m[..3].iter().all(|v| *v == 0.0));
    }
    // Floor-conditioned on an L: every object ends on the floor.
    let f = trained(&d, "f", true);
    let l = FloorPlan::l_shape(2.0);
    let g = generate_reported(&f, &Request { floors: vec![l], ..req.clone() }, |_, _| {}).expect("floor");
    let resolved: Vec<_> =
        g.scenes.iter().zip(&g.settle).filter(|(_, r)| r.resolved()).map(|(s, _)| s.clone()).collect();
    assert_eq!(out_of_floor(&resolved).0, 0.0);
    assert_eq!(collisions(&resolved).col_obj, 0.0);
    // Training measured where its data stands the wall pieces; the wall snap (on in raw
    // sampling too) stands more of them against a wall than the network alone, and a
    // card naming a class it does not have, or a gap the data cannot have, is refused.
    assert!(f.card.walls.contains_key("wardrobe") && f.card.walls.contains_key("double_bed"), "{:?}", f.card.walls);
    assert!(f.card.walls.values().all(|g| (0.0..=0.1).contains(g)), "{:?}", f.card.walls);
    let raw_on_l = Request { floors: vec![FloorPlan::l_shape(2.0)], count: 12, ..raw_req.clone() };
    let snapped = generate_reported(&f, &raw_on_l, |_, _| {}).expect("snapped").scenes;
    let free_req = Request { guidance: GuidanceConfig { wall_snap: false, ..GuidanceConfig::none() }, ..raw_on_l };
    let free = generate_reported(&f, &free_req, |_, _| {}).expect("free").scenes;
    let against = |sc: &[hierrel_scene::Scene]| -> usize {
        hierrel_scene::metrics::wall_counts(sc)
            .iter()
            .filter(|(c, _)| f.card.walls.contains_key(*c))
            .map(|(_, n)| n.1)
            .sum()
    };
    assert_ne!(snapped, free);
    assert!(against(&snapped) > against(&free), "{} vs {}", against(&snapped), against(&free));
    // Guided without the settle step: the clamp has the last word over the guided moves,
    // so every footprint ends on the floor.
    let rect = FloorPlan::rectangle(glam::DVec2::new(-2.5, -2.0), glam::DVec2::new(2.5, 2.0));
    let guided_only = Request {
        floors: vec![rect.clone()],
        count: 12,
        guidance: GuidanceConfig { settle: Some(false), ..GuidanceConfig::default() },
        ..raw_req.clone()
    };
    let g = generate_reported(&f, &guided_only, |_, _| {}).expect("guided, no settle");
    assert!(g.settle.is_empty());
    assert_eq!(out_of_floor(&g.scenes).0, 0.0);
    // A door: the door clamp keeps its clearance free of what fits beside it, where the
    // same rooms sampled without the door block it; without it (raw sampling by
    // default) the clamp keeps to the floor alone, and the door changes nothing.
    let door = hierrel_scene::Door { center: [0.0, -2.0], width: 0.9, inward: [0.0, 1.0] };
    let with_door = |r: &Request| Request { doors: vec![vec![door.clone()]], ..r.clone() };
    let door_clamp = Request {
        guidance: GuidanceConfig { door_clamp: true, ..guided_only.guidance.clone() },
        ..guided_only.clone()
    };
    let mut blind = generate_reported(&f, &door_clamp, |_, _| {}).expect("no door").scenes;
    blind.iter_mut().for_each(|s| s.doors = vec![door.clone()]);
    let seen = generate_reported(&f, &with_door(&door_clamp), |_, _| {}).expect("door").scenes;
    let (before, after) = (
        hierrel_scene::metrics::doors_blocked(&blind).expect("doors"),
        hierrel_scene::metrics::doors_blocked(&seen).expect("doors"),
    );
    let raw_rect = Request { guidance: GuidanceConfig::none(), ..guided_only.clone() };
    let mut raw_blind = generate_reported(&f, &raw_rect, |_, _| {}).expect("raw").scenes;
    raw_blind.iter_mut().for_each(|s| s.doors = vec![door.clone()]);
    assert_eq!(raw_blind, generate_reported(&f, &with_door(&raw_rect), |_, _| {}).expect("raw, door").scenes);
    assert!(before > 0.0 && after < before, "blocked {before} without the door in the clamp, {after} with it");
    let card_path = d.join("f/checkpoint/model.json");
    let card_path = if card_path.is_file() { card_path } else { d.join("f/model.json") };
    let text = std::fs::read_to_string(&card_path).expect("card");
    for (walls, needle) in [(("unicorn", 0.02), "'walls'"), (("wardrobe", 0.5), "'walls.wardrobe'")] {
        let mut card: serde_json::Value = serde_json::from_str(&text).expect("json");
        card["walls"] = serde_json::json!({ walls.0: walls.1 });
        let bad = card.to_string();
        let e = hierrel_config::model::ModelCard::from_json(&card_path, &bad).expect_err("refused").to_string();
        assert!(e.contains("model.json") && e.contains(needle), "{e}");
    }
    // Bad settings: refused before sampling, naming the setting.
    let bad = |g: GuidanceConfig| {
        generate_reported(&m, &Request { guidance: g, ..req.clone() }, |_, _| {}).expect_err("refused").to_string()
    };
    assert!(bad(GuidanceConfig { last_steps: Some(9), ..Default::default() }).contains("last_steps"));
    assert!(bad(GuidanceConfig { collision_weight: -1.0, ..Default::default() }).contains("collision_weight"));
    assert!(bad(GuidanceConfig { mode: GuidanceMode::Floor, ..Default::default() }).contains("unconditional"));
}

#[test]
fn warm_starts_are_recorded_through_resume_and_packing() {
    let d = tmp("lineage");
    let base = write(&d, "base.toml", &tiny("base", 3, false, ""));
    Trainer::open(&base, &d.join("base"), false, Device::Cpu).expect("open").run(|_| {}).expect("run");
    let base_card = LayoutModel::load(&d.join("base"), Device::Cpu).expect("load").card;
    assert!(base_card.warm_starts.is_empty());
    assert_eq!(base_card.total_steps(), 3);
    // Two warm starts deep: the history lists both sources, oldest first, with their own steps.
    let second =
        tiny("second", 2, false, "").replace("threads = 1", &format!("threads = 1\ninit_from = {:?}", d.join("base")));
    let second = write(&d, "second.toml", &second);
    Trainer::open(&second, &d.join("second"), false, Device::Cpu).expect("open").run(|_| {}).expect("run");
    let third = |steps: u64| {
        tiny("third", steps, false, "")
            .replace("threads = 1", &format!("threads = 1\ninit_from = {:?}", d.join("second")))
    };
    let cfg = write(&d, "third.toml", &third(2));
    Trainer::open(&cfg, &d.join("third"), false, Device::Cpu).expect("open").run(|_| {}).expect("run");
    // A resume keeps the history the first run recorded and counts on.
    let cfg = write(&d, "third.toml", &third(4));
    Trainer::open(&cfg, &d.join("third"), true, Device::Cpu).expect("resume").run(|_| {}).expect("run");
    let m = LayoutModel::load(&d.join("third"), Device::Cpu).expect("load");
    let history: Vec<(String, u64)> = m.card.warm_starts.iter().map(|w| (w.name.clone(), w.steps)).collect();
    assert_eq!(history, vec![("base".to_string(), 3), ("second".to_string(), 2)]);
    assert_eq!((m.card.step, m.card.total_steps()), (4, 9));
    // Packing keeps it.
    m.save(&d.join("packed"), true).expect("pack");
    assert_eq!(LayoutModel::load(&d.join("packed"), Device::Cpu).expect("load").card.warm_starts, m.card.warm_starts);
}

#[test]
fn warm_starts_warm_the_learning_rate_up() {
    use hierrel_model::train::{read_log, LOG_FILE, WARM_START_WARMUP};
    let d = tmp("warmup");
    let base = write(&d, "base.toml", &tiny("base", 3, false, ""));
    Trainer::open(&base, &d.join("base"), false, Device::Cpu).expect("open").run(|_| {}).expect("run");
    let lr_of = |dir: &Path| -> Vec<f64> { read_log(&dir.join(LOG_FILE)).expect("log").iter().map(|r| r.lr).collect() };
    // From scratch: the full rate from the first step (lr = 1e-3, constant schedule).
    assert!(lr_of(&d.join("base")).iter().all(|lr| (lr - 1e-3).abs() < 1e-12));
    // A warm start ramps up over WARM_START_WARMUP steps ...
    let warm =
        tiny("warm", 3, false, "").replace("threads = 1", &format!("threads = 1\ninit_from = {:?}", d.join("base")));
    let warm = write(&d, "warm.toml", &warm);
    Trainer::open(&warm, &d.join("warm"), false, Device::Cpu).expect("open").run(|_| {}).expect("run");
    let lrs = lr_of(&d.join("warm"));
    for (n, lr) in lrs.iter().enumerate() {
        let want = 1e-3 * (n + 1) as f64 / WARM_START_WARMUP as f64;
        assert!((lr - want).abs() < 1e-12, "step {}: {lr} vs {want}", n + 1);
    }
    // ... unless the configuration says otherwise.
    let set = tiny("set", 3, false, "")
        .replace("threads = 1", &format!("threads = 1\ninit_from = {:?}\nwarmup_steps = 2", d.join("base")));
    let set = write(&d, "set.toml", &set);
    Trainer::open(&set, &d.join("set"), false, Device::Cpu).expect("open").run(|_| {}).expect("run");
    assert_eq!(lr_of(&d.join("set")), vec![0.5e-3, 1e-3, 1e-3]);
    // A warm start across prediction targets (the base predicts ε) is refused, naming
    // both targets and the switch that allows it ...
    let x0 = |name: &str, extra: &str| {
        tiny(name, 1, false, "")
            .replace("diffusion_steps = 50", "diffusion_steps = 50\nprediction = \"x0\"")
            .replace("threads = 1", &format!("threads = 1\ninit_from = {:?}{extra}", d.join("base")))
    };
    let refused = write(&d, "x0.toml", &x0("x0", ""));
    let cfg = hierrel_config::train::TrainConfig::load(&refused).expect("config");
    let e = hierrel_model::train::check_sources(&cfg, &d).expect_err("--check refuses it too");
    assert!(e.to_string().contains("init_retarget"), "{e}");
    let e = Trainer::open(&refused, &d.join("x0"), false, Device::Cpu).err().expect("refused");
    let msg = e.to_string();
    assert!(
        msg.contains("init_from")
            && msg.contains("predicts epsilon")
            && msg.contains("x0")
            && msg.contains("init_retarget"),
        "{msg}"
    );
    // ... unless train.init_retarget says the change is deliberate.
    let allowed = write(&d, "x0r.toml", &x0("x0r", "\ninit_retarget = true"));
    Trainer::open(&allowed, &d.join("x0r"), false, Device::Cpu).expect("open").run(|_| {}).expect("run");
}

#[test]
fn features_left_out_of_the_diffusion_are_retrieved_by_class_and_x0_prediction_trains() {
    let d = tmp("nofeat");
    let text = tiny("nf", 3, false, "")
        .replace("diffusion_steps = 50", "diffusion_steps = 50\ndiffuse_features = false\nprediction = \"x0\"");
    let cfg = write(&d, "nf.toml", &text);
    let mut t = Trainer::open(&cfg, &d.join("nf"), false, Device::Cpu).expect("open");
    t.run(|r| assert!(r.diffusion.is_finite() && r.diffusion > 0.0)).expect("run");
    let m = LayoutModel::load(&d.join("nf"), Device::Cpu).expect("load");
    assert!(!m.card.model.diffuse_features);
    let req = Request { count: 4, seed: 5, sampler: SamplerChoice::Ddim { steps: 6, eta: 1.0 }, ..Default::default() };
    let rooms = generate(&m, &req, |_, _| {}).expect("generate");
    let variants = hierrel_data::synth::procedural_variants();
    let mut n = 0;
    for s in &rooms {
        for o in &s.objects {
            let of_class = &variants.by_class[&o.class];
            let id = o.model_id.as_ref().expect("a retrieved variant");
            assert!(of_class.iter().any(|(v, f)| v == id && *f == o.feature), "{}: {id}", o.class);
            n += 1;
        }
    }
    assert!(n > 0);
    // Completion keeps the given objects' own features.
    let given = given_room();
    let c = generate(&m, &Request { task: Task::Complete(given.objects[..2].to_vec()), ..req }, |_, _| {})
        .expect("complete");
    assert_eq!(&c[0].objects[..2], &given.objects[..2]);
}

/// EDM's preconditioning: training measures the data mean and scale of the position and
/// size channels into the card (the yaw, class and feature channels at scale 0:
/// predicted as x0; with every part the ±1 classes mostly −1 and a left-out feature part
/// at the floor scale), the model samples rooms, resumes to the same weights, and a card
/// without the scales is refused naming the field.
#[test]
fn edm_training_measures_the_data_scales_samples_and_resumes() {
    let d = tmp("edm");
    let text = tiny("e", 4, false, "")
        .replace("diffusion_steps = 50", "diffusion_steps = 50\ndiffuse_features = false\nprediction = \"edm\"");
    let text = text.replace("[train]", "[train]\nsnr_weight_clip = [1.0, 5.0]");
    let cfg = write(&d, "e.toml", &text);
    let mut t = Trainer::open(&cfg, &d.join("e"), false, Device::Cpu).expect("open");
    t.run(|r| assert!(r.diffusion.is_finite() && r.diffusion > 0.0, "{r:?}")).expect("run");
    let m = LayoutModel::load(&d.join("e"), Device::Cpu).expect("load");
    let sd = &m.card.model.sigma_data;
    assert_eq!(sd.len(), m.layout.dim());
    assert_eq!(m.schedule.sigma_data, *sd);
    let mu = &m.card.model.data_mean;
    assert_eq!((mu.len(), &m.schedule.data_mean), (sd.len(), mu));
    assert!(sd[..6].iter().all(|s| *s > 0.05 && *s < 1.0), "position and size: {sd:?}");
    assert!(sd[6..].iter().chain(&mu[6..]).all(|v| *v == 0.0), "yaw, classes and features as x0: {sd:?} {mu:?}");
    let every = "edm_parts = [\"translation\", \"size\", \"angle\", \"class\", \"feature\"]";
    let all = write(&d, "all.toml", &text.replace("prediction = \"edm\"", &format!("prediction = \"edm\"\n{every}")));
    let a = Trainer::open(&all, &d.join("all"), false, Device::Cpu).expect("open all").model;
    let (asd, amu) = (&a.card.model.sigma_data, &a.card.model.data_mean);
    let (classes, features) = (a.layout.class_range(), a.layout.feature_range());
    assert!(amu[classes.clone()].iter().all(|m| *m < 0.0), "±1 classes, mostly −1: {amu:?}");
    assert!(asd[classes].iter().all(|s| *s > 0.0 && *s <= 1.0), "{asd:?}");
    assert!(asd[features.clone()].iter().all(|s| *s == hierrel_model::model::MIN_SIGMA_DATA), "{asd:?}");
    assert!(amu[features].iter().all(|m| *m == 0.0), "{amu:?}");
    let req = Request { count: 3, seed: 5, sampler: SamplerChoice::Ddim { steps: 6, eta: 0.0 }, ..Default::default() };
    let rooms = generate(&m, &req, |_, _| {}).expect("generate");
    assert_eq!(rooms.len(), 3);
    // Resuming keeps the measured scales (they are not measured again).
    let resumed = Trainer::open(&cfg, &d.join("e"), true, Device::Cpu).expect("resume");
    assert_eq!(resumed.model.card.model.sigma_data, *sd);
    assert_eq!(weights(&resumed.model), weights(&t.model));
    let card = d.join("e/checkpoint/model.json");
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&card).expect("card")).expect("json");
    v["model"].as_object_mut().expect("model").remove("sigma_data");
    std::fs::write(&card, v.to_string()).expect("write");
    let e = LayoutModel::load(&d.join("e"), Device::Cpu).err().expect("no scales");
    assert!(e.to_string().contains("model.json") && e.to_string().contains("model.sigma_data"), "{e}");
    v["model"]["sigma_data"] = serde_json::json!([0.5, 0.5]);
    std::fs::write(&card, v.to_string()).expect("write");
    let e = LayoutModel::load(&d.join("e"), Device::Cpu).err().expect("too few scales");
    assert!(e.to_string().contains("model.sigma_data") && e.to_string().contains("found 2 values"), "{e}");
    v["model"]["sigma_data"] = serde_json::json!(sd);
    v["model"]["data_mean"] = serde_json::json!([0.0]);
    std::fs::write(&card, v.to_string()).expect("write");
    let e = LayoutModel::load(&d.join("e"), Device::Cpu).err().expect("too few means");
    assert!(e.to_string().contains("model.data_mean") && e.to_string().contains("found 1 values"), "{e}");
}

#[test]
fn older_models_are_refused_for_warm_starts_and_resumes_and_compact_keeps_exact_weights() {
    let d = tmp("older");
    // Compact checkpoints keep the float32 training weights even without an EMA.
    let compact = tiny("c", 2, false, "").replace("ema_decay = 0.9", "ema_decay = 0.0\ncompact_checkpoints = true");
    let cfg = write(&d, "c.toml", &compact);
    let mut t = Trainer::open(&cfg, &d.join("c"), false, Device::Cpu).expect("open");
    t.run(|_| {}).expect("run");
    assert!(d.join("c/checkpoint/training_weights.safetensors").is_file());
    let resumed = Trainer::open(&cfg, &d.join("c"), true, Device::Cpu).expect("resume");
    assert_eq!(weights(&resumed.model), weights(&t.model));
    // The same checkpoint as if written by a version-3 build: an unconditional model
    // is the same under 3 and 4, so it resumes (and stays version 3) and warm-starts.
    let card = d.join("c/checkpoint/model.json");
    let text = std::fs::read_to_string(&card).expect("card");
    assert!(text.contains("\"version\": 4"), "{text}");
    std::fs::write(&card, text.replace("\"version\": 4", "\"version\": 3")).expect("write");
    let v3 = Trainer::open(&cfg, &d.join("c"), true, Device::Cpu).expect("a version-3 checkpoint resumes");
    assert_eq!((v3.model.card.version, weights(&v3.model)), (3, weights(&t.model)));
    for (name, floor) in [("w3", false), ("w3f", true)] {
        // Into an unconditional run and into a version-4 floor run (new floor encoder).
        let warm3 = tiny(name, 2, floor, "").replace("threads = 1", "threads = 1\ninit_from = \"c\"");
        let cfg3 = write(&d, &format!("{name}.toml"), &warm3);
        Trainer::open(&cfg3, &d.join(name), false, Device::Cpu).expect("a version-3 warm start");
    }
    // As if written by a version-2 build: no resume, no warm start.
    std::fs::write(&card, text.replace("\"version\": 4", "\"version\": 2")).expect("write");
    let e = Trainer::open(&cfg, &d.join("c"), true, Device::Cpu).err().expect("refused");
    assert!(e.to_string().contains("older build") && e.to_string().contains("model.json"), "{e}");
    let warm = tiny("w", 2, false, "").replace("threads = 1", "threads = 1\ninit_from = \"c\"");
    let wcfg = write(&d, "w.toml", &warm);
    let e = Trainer::open(&wcfg, &d.join("w"), false, Device::Cpu).err().expect("refused");
    assert!(e.to_string().contains("version 2") && e.to_string().contains("init_from"), "{e}");
}

/// A data set whose largest bedroom holds 13 objects (ATISS keeps such 3D-FRONT
/// bedrooms; the default bedroom layout has 12 slots) trains a 13-slot model, which
/// resumes, loads and generates rooms of up to 13 objects.
#[test]
fn rooms_larger_than_the_default_layout_widen_the_model() {
    let d = tmp("slots");
    let mut set = hierrel_data::synth::synthesize(
        &hierrel_data::synth::SynthConfig { room: RoomType::Bedroom, count: 24, seed: 3, test_fraction: 0.0 },
        &hierrel_data::future::shipped_extent_table().expect("table"),
    )
    .expect("synth");
    let big = set.scenes.iter_mut().max_by_key(|s| s.objects.len()).expect("rooms");
    while big.objects.len() < 13 {
        let mut o = big.objects[big.objects.len() - 1].clone();
        o.position[1] += 0.05;
        big.objects.push(o);
    }
    hierrel_scene::io::save_scene_set(&d.join("rooms.json"), &set).expect("save");
    let text = tiny("w", 2, false, "").replace("synth_count = 24\nsynth_seed = 3", "dataset = \"rooms.json\"");
    let cfg = write(&d, "w.toml", &text);
    let mut t = Trainer::open(&cfg, &d.join("w"), false, Device::Cpu).expect("open");
    t.run(|_| {}).expect("run");
    let m = LayoutModel::load(&d.join("w"), Device::Cpu).expect("load");
    assert_eq!((m.card.slots, m.card.model.slots, m.layout.slots), (13, Some(13), 13));
    let req = Request { count: 2, seed: 1, sampler: SamplerChoice::Ddim { steps: 4, eta: 0.0 }, ..Default::default() };
    let rooms = generate(&m, &req, |_, _| {}).expect("generate");
    assert!(rooms.iter().all(|s| s.objects.len() <= 13));
    // Resuming the run keeps its width.
    let more = write(&d, "w.toml", &text.replace("steps = 2\n", "steps = 3\n"));
    let mut t = Trainer::open(&more, &d.join("w"), true, Device::Cpu).expect("resume");
    t.run(|_| {}).expect("run");
    assert_eq!(LayoutModel::load(&d.join("w"), Device::Cpu).expect("load").card.slots, 13);
    // A card whose slots disagree with its settings is refused, naming the field.
    let card = d.join("w/checkpoint/model.json");
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&card).expect("card")).expect("json");
    v["slots"] = 12.into();
    std::fs::write(&card, v.to_string()).expect("write");
    let e = LayoutModel::load(&d.join("w"), Device::Cpu).err().expect("refused");
    assert!(e.to_string().contains("slots"), "{e}");
}

/// `train.validate_every`: the held-out and training probes before the first step and
/// every N steps, in `validation.jsonl`; a resume cuts it back to the checkpoint and
/// continues without repeating a line; the probes repeat exactly (fixed noise) and the
/// line at step 0 is the loss of the untrained sampling model.
#[test]
fn validation_logs_held_out_and_training_losses_through_a_resume() {
    use hierrel_model::train::{read_validation, Validation, VALIDATION_FILE};
    let d = tmp("validation");
    let cfg = |steps: u64| tiny("v", steps, true, "").replace("threads = 1", "threads = 1\nvalidate_every = 2");
    let path = write(&d, "v.toml", &cfg(4));
    let run = d.join("run");
    let mut t = Trainer::open(&path, &run, false, Device::Cpu).expect("open");
    let untrained = {
        let text = std::fs::read_to_string(&path).expect("read");
        let c = TrainConfig::from_toml(&path, &text).expect("config");
        let v = Validation::of_config(&t.model, &c, &d).expect("probes");
        assert!(!v.held_out.is_empty() && v.training.len() >= v.held_out.len(), "24 rooms, a fifth held out");
        let a = v.measure(&t.model, &c.train, 0);
        assert_eq!(a, v.measure(&t.model, &c.train, 0), "fixed noise: the same numbers twice");
        a
    };
    t.run(|_| {}).expect("run");
    let log = read_validation(&run.join(VALIDATION_FILE)).expect("read");
    assert_eq!(log.iter().map(|r| r.step).collect::<Vec<_>>(), vec![0, 2, 4]);
    assert_eq!(log[0], untrained, "before the first step: the model as initialised");
    assert!(run.join(hierrel_model::train::HELDOUT_CURVE_FILE).is_file(), "the probes drawn");
    assert!(log.iter().all(|r| r.held_out.is_finite() && r.held_out > 0.0 && r.training > 0.0), "{log:?}");
    assert!(log[2].training != log[0].training, "training moves the probe: {log:?}");
    // A line past the checkpoint (a run killed after validating) is dropped on resume.
    let extra = format!("{}\n", serde_json::json!({"step": 5, "held_out": 1.0, "training": 1.0}));
    let mut text = std::fs::read_to_string(run.join(VALIDATION_FILE)).expect("read");
    text.push_str(&extra);
    std::fs::write(run.join(VALIDATION_FILE), text).expect("write");
    let path = write(&d, "v.toml", &cfg(6));
    Trainer::open(&path, &run, true, Device::Cpu).expect("resume").run(|_| {}).expect("run");
    let log = read_validation(&run.join(VALIDATION_FILE)).expect("read");
    assert_eq!(log.iter().map(|r| r.step).collect::<Vec<_>>(), vec![0, 2, 4, 6]);
    // Without held-out rooms there is nothing to validate on: the error says so.
    let none = write(&d, "none.toml", &cfg(2).replace("synth_seed = 3", "synth_seed = 3\ntest_fraction = 0.0"));
    let e = Trainer::open(&none, &d.join("none"), false, Device::Cpu).err().expect("no test rooms");
    assert!(e.to_string().contains("no held-out (test) bedroom rooms"), "{e}");
}

/// `train.base_lr_scale = 0` trains the floor encoder alone: every other tensor keeps
/// the weights it started from; the setting is refused outside floor models and out of
/// [0, 1].
#[test]
fn base_lr_scale_zero_trains_only_the_floor_encoder() {
    let d = tmp("baselr");
    let cfg = tiny("b", 3, true, "").replace("ema_decay = 0.9", "ema_decay = 0.0\nbase_lr_scale = 0.0");
    let path = write(&d, "b.toml", &cfg);
    let mut t = Trainer::open(&path, &d.join("run"), false, Device::Cpu).expect("open");
    let named = |m: &LayoutModel| -> Vec<(String, Vec<f32>)> {
        let mut v: Vec<(String, tch::Tensor)> = m.vs.variables().into_iter().collect();
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v.into_iter().map(|(n, t)| (n, Vec::<f32>::try_from(t.flatten(0, -1)).expect("values"))).collect()
    };
    let before = named(&t.model);
    t.run(|_| {}).expect("run");
    let after = named(&t.model);
    let prefix = format!("{}.", hierrel_model::model::FLOOR_ENCODER);
    let changed: Vec<&str> = before.iter().zip(&after).filter(|(b, a)| b.1 != a.1).map(|(b, _)| b.0.as_str()).collect();
    assert!(!changed.is_empty(), "the floor encoder trains");
    assert!(changed.iter().all(|n| n.starts_with(&prefix)), "only floor.* tensors move: {changed:?}");
    for (bad, want) in [
        (
            tiny("u", 2, false, "").replace("threads = 1", "threads = 1\nbase_lr_scale = 0.5"),
            "needs model.floor_conditioned",
        ),
        (cfg.replace("base_lr_scale = 0.0", "base_lr_scale = 1.5"), "expected 0 ≤ s ≤ 1"),
    ] {
        let p = write(&d, "bad.toml", &bad);
        let e = TrainConfig::from_toml(&p, &bad).expect_err("refused");
        assert!(e.to_string().contains("train.base_lr_scale") && e.to_string().contains(want), "{e}");
    }
}

/// `data.mirrors` adds every training room's mirror image: eight entries per room with
/// the quarter turns, in the same bounds, each with its own triplets and floor; a floor
/// model with the triplet losses trains on them.
#[test]
fn mirror_augmentation_doubles_the_entries_and_trains() {
    let d = tmp("mirrors");
    let plain = write(&d, "p.toml", &tiny("p", 2, true, ""));
    let cfg = tiny("m", 2, true, "").replace("synth_seed = 3", "synth_seed = 3\nmirrors = true");
    let mirrored = write(&d, "m.toml", &cfg);
    let p = Trainer::open(&plain, &d.join("p"), false, Device::Cpu).expect("open p");
    let mut m = Trainer::open(&mirrored, &d.join("m"), false, Device::Cpu).expect("open m");
    assert!(p.entries() > 0 && p.entries().is_multiple_of(4));
    assert_eq!(m.entries(), 2 * p.entries());
    assert_eq!(m.model.card.bounds, p.model.card.bounds, "a mirrored room fits the rooms' symmetric bounds");
    m.run(|r| assert!(r.loss.is_finite() && r.o2r > 0.0 && r.o2o > 0.0 && r.c2c > 0.0, "{r:?}")).expect("run");
    // The setting shapes the trajectory: a resume without it is refused.
    let flipped =
        write(&d, "m.toml", &cfg.replace("mirrors = true", "mirrors = false").replace("steps = 2", "steps = 3"));
    let e = Trainer::open(&flipped, &d.join("m"), true, Device::Cpu).err().expect("refused");
    assert!(e.to_string().contains("differs from the configuration"), "{e}");
}

/// The spike guard (`train.skip_loss_spikes`): once a window of steps is logged, a step
/// whose loss is above the factor times the window's median leaves the weights as they
/// were, the others train; a resumed run rebuilds the window from its log and skips the
/// steps an uninterrupted one skips; factors of 1 or less are refused.
#[test]
fn spike_guard_skips_the_steps_above_the_median_and_resumes_alike() {
    use hierrel_model::train::SPIKE_WINDOW;
    let d = tmp("spikes");
    let steps = SPIKE_WINDOW as u64 + 30;
    // A factor just above 1 makes about half the steps after the window "spikes".
    let cfg = |n: u64| {
        tiny("s", n, false, "")
            .replace("o2r = 0.025\no2o = 0.05\nc2c = 0.04", "o2r = 0.0\no2o = 0.0\nc2c = 0.0")
            .replace("checkpoint_every = 2", "checkpoint_every = 1000\nskip_loss_spikes = 1.02")
    };
    let path = write(&d, "s.toml", &cfg(steps));
    let mut t = Trainer::open(&path, &d.join("run"), false, Device::Cpu).expect("open");
    let weights = |m: &LayoutModel| -> Vec<Vec<f32>> {
        let mut v: Vec<(String, tch::Tensor)> = m.vs.variables().into_iter().collect();
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v.into_iter().map(|(_, t)| Vec::<f32>::try_from(t.flatten(0, -1)).expect("values")).collect()
    };
    let mut log = Vec::new();
    for _ in 0..steps {
        let before = weights(&t.model);
        let r = t.train_step();
        assert_eq!(weights(&t.model) == before, r.skipped, "step {}: skipped = unchanged weights", r.step);
        log.push(r);
    }
    let skipped: Vec<u64> = log.iter().filter(|r| r.skipped).map(|r| r.step).collect();
    assert!(skipped.iter().all(|&s| s > SPIKE_WINDOW as u64), "no guard before a full window: {skipped:?}");
    assert!((5..25).contains(&skipped.len()), "about half of the last 30 steps: {skipped:?}");
    for (i, r) in log.iter().enumerate().skip(SPIKE_WINDOW) {
        let mut w: Vec<f64> = log[i - SPIKE_WINDOW..i].iter().map(|r| r.loss).collect();
        w.sort_by(f64::total_cmp);
        let median = 0.5 * (w[SPIKE_WINDOW / 2 - 1] + w[SPIKE_WINDOW / 2]);
        assert_eq!(r.skipped, r.loss > 1.02 * median, "step {}: loss {} against median {median}", r.step, r.loss);
    }
    // The same run interrupted 20 steps before its end and resumed.
    let short = write(&d, "short.toml", &cfg(steps - 20));
    Trainer::open(&short, &d.join("resumed"), false, Device::Cpu).expect("open").run(|_| {}).expect("run");
    let full = write(&d, "full.toml", &cfg(steps));
    Trainer::open(&full, &d.join("resumed"), true, Device::Cpu).expect("resume").run(|_| {}).expect("run");
    let resumed = read_log(&d.join("resumed").join("log.jsonl")).expect("log");
    let flags = |l: &[StepLog]| l.iter().map(|r| (r.step, r.skipped)).collect::<Vec<_>>();
    assert_eq!(flags(&resumed), flags(&log), "the resumed run skips the same steps");
    assert!(resumed.iter().zip(&log).all(|(a, b)| a.loss == b.loss), "and sees the same losses");
    for bad in ["1.0", "-2", "nan", "inf"] {
        let text = cfg(4).replace("skip_loss_spikes = 1.02", &format!("skip_loss_spikes = {bad}"));
        let p = write(&d, "bad.toml", &text);
        let e = TrainConfig::from_toml(&p, &text).expect_err("refused");
        assert!(e.to_string().contains("train.skip_loss_spikes") && e.to_string().contains("above 1"), "{bad}: {e}");
    }
}
