//! Writes the training set of the synthetic grounding models: seeded scenes rendered with sensor
//! noise, objects found by the same objectness and features as the perception process, each
//! labelled with the ground truth of the object most of its pixels belong to.
//!
//! `cargo run --release -p perception_proc --example make_dataset -- <out dir> <scenes> <first seed>`
//! writes `crops.npy` (N x 3 x 32 x 32, f32 in [0, 1]), `histograms.npy` (N x 216, f32),
//! `categories.npy` (N, i64: index into `meta.json`'s categories), `colors.npy` (N x 10, f32
//! multi-hot) and `meta.json`.

use igrasp_config::Config;
use perception_proc::features::{self, CropPolicy, HISTOGRAM_BINS};
use perception_proc::objectness::{Objectness, ObjectnessConfig};
use shm_types::{FrameView, N_COLORS};
use std::io::Write;
use std::path::Path;

const CROP: usize = 32;
const WINDOW_M: f64 = 0.24;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = Path::new(
        args.get(1)
            .ok_or("usage: make_dataset <out dir> <scenes> <first seed>")?,
    );
    let scenes: u64 = args.get(2).map_or(Ok(400), |s| s.parse())?;
    // 2^40 up: seeds perception-eval and the tests never use.
    let first: u64 = args.get(3).map_or(Ok(1 << 40), |s| s.parse())?;
    let config = Config::defaults()?;
    let catalog = sim::Catalog::builtin()?;
    let categories = catalog.categories();
    let header = sim::frame_header(&config.camera);
    let n_px = header.width as usize * header.height as usize;
    let mut payload = vec![0; header.payload_len()];
    let mut truth = vec![0u32; n_px];
    let mut objectness = Objectness::new(ObjectnessConfig::from_config(&config.perception));
    let (mut crops, mut hists, mut cats, mut colors) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut crop = vec![0.0f32; 3 * CROP * CROP];
    let mut hist = [0.0f32; HISTOGRAM_BINS];
    for seed in first..first + scenes {
        let scene = sim::Scene::generate(&catalog, &sim::SceneLayout::default(), seed);
        sim::Renderer::new(&scene).render(
            &header,
            &sim::SensorNoise::d415(seed),
            &mut payload,
            Some(&mut truth),
        );
        let frame = FrameView::new(&header, &payload)?;
        objectness.process(&frame, &header.camera_in_base);
        let labels = objectness.labels();
        for cluster in objectness.clusters() {
            let mut votes = vec![0usize; scene.objects.len() + 1];
            for (l, t) in labels.iter().zip(&truth) {
                if *l == cluster.label {
                    votes[*t as usize] += 1;
                }
            }
            let (id, count) = votes.iter().enumerate().max_by_key(|(_, c)| **c).unwrap();
            if id == 0 || *count * 10 < cluster.pixels * 8 {
                continue;
            }
            let object = &scene.objects[id - 1];
            features::crop(
                &frame,
                labels,
                cluster,
                CropPolicy::AlignedMetric { window_m: WINDOW_M },
                header.intrinsics.fx,
                CROP,
                &mut crop,
            );
            features::color_histogram(&frame, labels, cluster, &mut hist);
            crops.extend_from_slice(&crop);
            hists.extend_from_slice(&hist);
            cats.push(
                categories
                    .iter()
                    .position(|c| *c == object.category())
                    .unwrap() as i64,
            );
            let mut hot = [0.0f32; N_COLORS];
            for c in object.entry.color_indices() {
                hot[c] = 1.0;
            }
            colors.extend_from_slice(&hot);
        }
    }
    std::fs::create_dir_all(out)?;
    let n = cats.len();
    write_npy(
        &out.join("crops.npy"),
        "<f4",
        &[n, 3, CROP, CROP],
        bytemuck_f32(&crops),
    )?;
    write_npy(
        &out.join("histograms.npy"),
        "<f4",
        &[n, HISTOGRAM_BINS],
        bytemuck_f32(&hists),
    )?;
    write_npy(
        &out.join("colors.npy"),
        "<f4",
        &[n, N_COLORS],
        bytemuck_f32(&colors),
    )?;
    let cat_bytes: Vec<u8> = cats.iter().flat_map(|c| c.to_le_bytes()).collect();
    write_npy(&out.join("categories.npy"), "<i8", &[n], cat_bytes)?;
    let meta = serde_json::json!({
        "scenes": scenes, "first_seed": first, "samples": n,
        "categories": categories, "colors": shm_types::COLORS,
        "crop_px": CROP, "window_m": WINDOW_M,
    });
    std::fs::write(out.join("meta.json"), serde_json::to_string_pretty(&meta)?)?;
    println!("{n} objects from {scenes} scenes");
    Ok(())
}

fn bytemuck_f32(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// NumPy's .npy format, version 1.0.
fn write_npy(file: &Path, dtype: &str, shape: &[usize], data: Vec<u8>) -> std::io::Result<()> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '{dtype}', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut f = std::io::BufWriter::new(std::fs::File::create(file)?);
    f.write_all(b"\x93NUMPY\x01\x00")?;
    f.write_all(&(header.len() as u16).to_le_bytes())?;
    f.write_all(header.as_bytes())?;
    f.write_all(&data)
}
