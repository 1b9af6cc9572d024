//! Renders seeded scenes into a recording folder: `cargo run -p sim --example render_scene --
//! <out dir> <first seed> <count>`.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = std::path::PathBuf::from(args.get(1).map_or("target/scenes", String::as_str));
    let first: u64 = args.get(2).map_or(Ok(1), |s| s.parse())?;
    let count: u64 = args.get(3).map_or(Ok(1), |s| s.parse())?;
    let catalog = sim::Catalog::builtin()?;
    let header = sim::frame_header(&igrasp_config::Config::defaults()?.camera);
    let mut payload = vec![0; header.payload_len()];
    for seed in first..first + count {
        let scene = sim::Scene::generate(&catalog, &sim::SceneLayout::default(), seed);
        sim::Renderer::new(&scene).render(
            &header,
            &sim::SensorNoise::d415(seed),
            &mut payload,
            None,
        );
        sim::recorded::write_frame(&out, &format!("{seed:06}"), &header, &payload)?;
        let names: Vec<_> = scene
            .objects
            .iter()
            .map(|o| o.entry.name.as_str())
            .collect();
        println!("{seed}: {}", names.join(", "));
    }
    Ok(())
}
