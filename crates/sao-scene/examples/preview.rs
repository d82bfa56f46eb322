//! Writes PNG previews of a scene: normals, SAO (`pc()`), truth and the error heat map.
//!
//! `cargo run --release -p sao-scene --example preview -- [builtin|sponza|van-gogh|cornell|bunny] [out-dir] [width height]`
//! (shared scenes need `SAO_DATA_DIR`).

use std::path::{Path, PathBuf};

use sao_scene::ground_truth::TruthSettings;
use sao_scene::shared::SharedScene;
use sao_scene::{quality, Scene, Tracer};

fn write_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), Box<dyn std::error::Error>> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut enc = png::Encoder::new(file, width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header()?.write_image_data(rgb)?;
    Ok(())
}

fn grey(v: &[f32]) -> Vec<u8> {
    v.iter()
        .flat_map(|&x| [(x.clamp(0.0, 1.0) * 255.0).round() as u8; 3])
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("builtin");
    let out = PathBuf::from(args.get(2).map(String::as_str).unwrap_or("/tmp/sao-preview"));
    let width: u32 = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(960);
    let height: u32 = args.get(4).map(|s| s.parse()).transpose()?.unwrap_or(540);
    std::fs::create_dir_all(&out)?;
    let (scene, camera, radius) = if name == "builtin" {
        let (s, c) = Scene::builtin();
        (s, c, 1.0)
    } else {
        let which = SharedScene::from_name(name).ok_or("unknown scene")?;
        let dir = sao_scene::shared::data_dir().ok_or("set SAO_DATA_DIR")?;
        (
            which.load(&dir)?,
            which.camera().ok_or("no camera")?,
            which.suggested_radius(),
        )
    };
    let tracer = Tracer::new(&scene);
    let view = camera.view(width, height)?;
    let settings = sao::Settings {
        radius,
        ..sao::Settings::pc()
    };
    let truth = TruthSettings {
        stride: 2,
        rays: 64,
        ..TruthSettings::default()
    };
    let e = quality::evaluate(&tracer, &view, &settings, &truth, None)?;
    let normals: Vec<u8> = e
        .frame
        .normals
        .iter()
        .flat_map(|n| n.map(|c| ((c * 0.5 + 0.5) * 255.0).round() as u8))
        .collect();
    write_png(&out.join(format!("{name}_normals.png")), width, height, &normals)?;
    write_png(
        &out.join(format!("{name}_sao.png")),
        width,
        height,
        &grey(&e.sao_visibility),
    )?;
    let (tw, th) = (e.truth.width, e.truth.height);
    write_png(
        &out.join(format!("{name}_truth.png")),
        tw,
        th,
        &grey(&e.truth.visibility),
    )?;
    write_png(
        &out.join(format!("{name}_heat.png")),
        tw,
        th,
        &e.comparison.heat_map.data,
    )?;
    println!(
        "{name}: {} triangles; {:?}",
        scene.triangle_count(),
        e.comparison.metrics
    );
    Ok(())
}
