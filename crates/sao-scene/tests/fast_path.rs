//! The core's SIMD kernels equal its scalar reference on the built-in scene (CPU speed
//! issue): every intermediate, bit for bit, for each available instruction set.

use sao::{Falloff, Isa, Sao, Settings};
use sao_scene::{render, Scene, Tracer};

#[test]
fn every_instruction_set_gives_the_reference_bits_on_the_builtin_scene() {
    let (scene, camera) = Scene::builtin();
    let tracer = Tracer::new(&scene);
    let view = camera.view(321, 181).unwrap();
    let frame = render(&tracer, &view);
    let image = frame.depth_image();
    let run = |isa: Isa, settings: Settings| {
        let mut sao = Sao::new(settings).unwrap();
        sao.set_isa(isa);
        sao.compute(&image, &view.projection).unwrap();
        (
            sao.pyramid()
                .all_levels()
                .iter()
                .map(|z| z.to_bits())
                .collect::<Vec<_>>(),
            sao.raw_visibility().to_vec(),
            sao.keys().to_vec(),
            sao.blurred_h().to_vec(),
            sao.visibility().iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            sao.visibility_u8().to_vec(),
        )
    };
    for (i, samples) in [1, 6, 11, 20, 80, 99].into_iter().enumerate() {
        let settings = Settings {
            samples,
            falloff: Falloff::ALL[i % 4],
            radius: 0.5 + i as f32,
            ..Settings::pc()
        };
        let reference = run(Isa::REFERENCE, settings);
        for isa in Isa::available() {
            assert!(
                run(isa, settings) == reference,
                "{isa} differs from the reference for {settings:?}"
            );
        }
    }
}
