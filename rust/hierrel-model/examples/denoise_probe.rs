//! How precisely a model denoises data rooms near the clean end: the objects' position
//! errors in its `x̄0` from data rooms noised to step t and, for a floor model, the wall
//! pieces' back gaps (issue 15: where the spread of the wall pieces around their walls
//! comes from).
//!
//!     cargo run --release -p hierrel-model --example denoise_probe -- MODEL SCENES.json [ROOMS] [T...]
//!
//! MODEL is a model folder (or training run), SCENES.json the data set it was trained on
//! (its training rooms are read, as they are, without rotations); ROOMS (default 256)
//! rooms are noised with seed 7 at each step T (default 0 5 10 20 30 50 100 200) and
//! denoised once under `x_t` and once under that first estimate (as sampling reads the
//! floor under the previous `x̄0`). Printed per step: for floor models the wall pieces
//! (the data's backs within 10 cm of the outline, at most 1 cm behind), the quartiles of
//! their `x̄0` back gaps and the share against the wall; for every model the median and
//! RMS floor-plane position error of every object, metres (the median is blind to
//! interchangeable objects, such as dining chairs, swapping slots).

use hierrel_model::diffusion::NoiseSource;
use hierrel_model::floor::{against_wall, floor_mask, signed_back_gaps, FloorEdges};
use hierrel_model::model::LayoutModel;
use hierrel_model::tensors::{metric_boxes, TensorDataset};
use hierrel_scene::metrics::{quantile, quantiles};
use hierrel_scene::scene::Split;
use hierrel_scene::Scene;
use std::path::Path;
use tch::{Device, Kind, Tensor};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        return Err("usage: denoise_probe MODEL SCENES.json [ROOMS] [T...]".into());
    }
    let model = LayoutModel::load(Path::new(&args[0]), Device::Cpu)?;
    let set = hierrel_scene::io::load_scene_set(Path::new(&args[1]))?;
    let rooms: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(256);
    let steps: Vec<i64> = if args.len() > 3 {
        args[3..].iter().map(|s| s.parse()).collect::<Result<_, _>>()?
    } else {
        vec![0, 5, 10, 20, 30, 50, 100, 200]
    };
    let scenes: Vec<&Scene> = set.scenes.iter().filter(|s| s.split != Some(Split::Test)).take(rooms).collect();
    let bounds = model.card.bounds.clone();
    let data = TensorDataset::from_scenes(&scenes, model.layout, bounds.clone(), false)?;
    let b = data.batch(&(0..scenes.len()).collect::<Vec<_>>(), Device::Cpu);
    if !model.card.model.diffuse_features {
        let fr = model.layout.feature_range();
        let _ = b.x.narrow(-1, fr.start as i64, fr.len() as i64).zero_();
    }
    let masks: Vec<Vec<u8>> = scenes.iter().map(|s| floor_mask(&s.floor, model.card.room_type)).collect();
    let outlines: Vec<Vec<[f32; 4]>> = scenes.iter().map(|s| FloorEdges::outline_of(&s.floor)).collect();
    let floor = model.floor_conditioned().then(|| {
        model.floor_input(
            &masks.iter().map(|m| m.as_slice()).collect::<Vec<_>>(),
            &outlines.iter().map(|o| o.as_slice()).collect::<Vec<_>>(),
        )
    });
    let real = b.mask.to_kind(Kind::Bool);
    let wall = floor.as_ref().map(|f| against_wall(&signed_back_gaps(&b.x, &f.outlines, &bounds)).logical_and(&real));
    let pos = |x: &Tensor| {
        let p = metric_boxes(x, &bounds).position;
        Tensor::stack(&[p.select(-1, 0), p.select(-1, 2)], -1)
    };
    let truth = pos(&b.x);
    let clip = model.encoding().x0_clip;
    println!(
        "{}: {} rooms, {} objects, {} wall pieces",
        args[0],
        scenes.len(),
        real.sum(Kind::Int64).int64_value(&[]),
        wall.as_ref().map_or(0, |w| w.sum(Kind::Int64).int64_value(&[]))
    );
    println!("| t | noise (m, x) | wall gap p25 | median | p75 | against | median error (m) | RMS error (m) |");
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|");
    // One draw of the noise, scaled to each step: the rows differ by the step alone.
    let noise = NoiseSource::new(7).randn(&b.x.size(), Device::Cpu);
    for &step in &steps {
        let t = Tensor::full([scenes.len() as i64], step, (Kind::Int64, Device::Cpu));
        let xt = model.schedule.add_noise(&b.x, &noise, &t);
        let x0 = tch::no_grad(|| {
            let f = floor.as_ref();
            let first =
                model.schedule.x0_from(&xt, &model.forward(&xt, &t, f), &t, model.prediction()).clamp(-clip, clip);
            let out = model.forward_at(&xt, &t, f, Some(&first));
            model.schedule.x0_from(&xt, &out, &t, model.prediction()).clamp(-clip, clip)
        });
        let walls = match (&floor, &wall) {
            (Some(f), Some(w)) => {
                let g = signed_back_gaps(&x0, &f.outlines, &bounds);
                let n = w.sum(Kind::Float).double_value(&[]).max(1.0);
                let against = against_wall(&g).logical_and(w).sum(Kind::Float).double_value(&[]) / n;
                let gv: Vec<f64> = Vec::<f32>::try_from(&g.masked_select(w))?.into_iter().map(f64::from).collect();
                match quantiles(&gv, &[0.25, 0.5, 0.75]) {
                    Some(q) => format!("{:+.3} | {:+.3} | {:+.3} | {against:.3}", q[0], q[1], q[2]),
                    None => "– | – | – | –".into(),
                }
            }
            _ => "– | – | – | –".into(),
        };
        let err = (pos(&x0) - &truth).square().sum_dim_intlist(-1, false, Kind::Float).masked_select(&real);
        let ev: Vec<f64> = Vec::<f32>::try_from(&err)?.into_iter().map(|v| f64::from(v).sqrt()).collect();
        let rms = err.mean(Kind::Float).double_value(&[]).sqrt();
        // The noise's size in metres along x at this step: √(1−ᾱ)/√ᾱ × the half range.
        let ab = model.schedule.alpha_bar(step);
        let half = 0.5 * (bounds.translations[3] - bounds.translations[0]) as f64;
        println!(
            "| {step} | {:.3} | {walls} | {:.3} | {rms:.3} |",
            ((1.0 - ab) / ab).sqrt() * half,
            quantile(&ev, 0.5).unwrap_or(f64::NAN)
        );
    }
    Ok(())
}
