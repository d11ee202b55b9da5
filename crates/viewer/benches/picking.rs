//! Surface picking and OBJ binding: building the BVH over the skinned avatar (what a click
//! after a drag costs), one picking ray, and binding the MakeHuman base mesh to the skeleton
//! (read from the repository's `data/mesh/`).
//!
//! Run with `cargo bench -p viewer --bench picking`.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use stage::camera::Ray;
use stage::obj_avatar::{bind_obj_human, load_obj_human};
use stage::{Scene, Session};
use viewer::picking::SurfacePicker;

fn bench_picking(c: &mut Criterion) {
    let mut world = Session::from_scene(&Scene::default_scene()).expect("default scene");
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/mesh/makehuman_base.obj");
    let human = Some(load_obj_human(&mesh).expect("the MakeHuman mesh of data/mesh/"));
    let ray = Ray {
        origin: Vec3::new(2.0, 0.0, 1.3),
        direction: -Vec3::X,
    };
    let mut meshes = vec![("procedural", world.avatar.clone())];
    if let Some(h) = &human {
        let (m, _) = bind_obj_human(&world.model, h).expect("bind");
        meshes.push(("MakeHuman", m));
    }
    for (name, mesh) in meshes {
        world.avatar = mesh;
        world.update_kinematics().expect("kinematics");
        let tris = world.avatar.indices.len() / 3;
        let mut picker = SurfacePicker::default();
        c.bench_function(
            &format!("BVH build, {name} avatar ({tris} triangles)"),
            |b| {
                b.iter(|| {
                    picker.build(&world.skinned_positions, &world.avatar.indices);
                    black_box(&picker);
                })
            },
        );
        c.bench_function(&format!("pick ray, {name} avatar"), |b| {
            b.iter(|| black_box(picker.cast(black_box(&ray))))
        });
    }
    if let Some(h) = &human {
        c.bench_function("bind MakeHuman base mesh to P50M", |b| {
            b.iter(|| black_box(bind_obj_human(&world.model, h).expect("bind")))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(std::time::Duration::from_secs(3));
    targets = bench_picking
}
criterion_main!(benches);
