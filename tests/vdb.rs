//! OpenVDB density grids: fixtures written by OpenVDB itself (`tools/vdb/make_fixtures.py`,
//! python3-openvdb 10), read by Cloudscape's own reader.
//!
//! Each readable fixture is compared with OpenVDB's densification of the same grid
//! (`copyToArray` over the active box, in `<name>.expected.npy`) for exact equality, and its
//! box with the one `fixtures.json` records; the validation blob must load as the very data of
//! `blob.npy` and render the same image bit for bit. The bad files must be errors naming the
//! file and what is wrong.

use cloudscape::{DebugView, DensityGrid};
use cloudscape_suite::{render_sized, repo_root, validation};
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    repo_root().join("tests/references/vdb").join(name)
}

fn fixtures_json() -> serde_json::Value {
    let path = fixture("fixtures.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

fn vec3(v: &serde_json::Value) -> [f32; 3] {
    [0, 1, 2].map(|i| v[i].as_f64().unwrap() as f32)
}

/// Loads `<name>.vdb`, checks it against OpenVDB's dense copy and its recorded box.
fn check_against_openvdb(name: &str, expected: &str) -> DensityGrid {
    let grid = DensityGrid::load(fixture(&format!("{name}.vdb"))).unwrap_or_else(|e| panic!("{e}"));
    let dense = DensityGrid::load(fixture(expected)).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(grid.size, dense.size, "{name}: shape");
    let differ = grid.data.iter().zip(&dense.data).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "{name}: {differ} voxels differ from OpenVDB's copyToArray");
    let meta = &fixtures_json()[name];
    let bounds = grid.domain().expect("a .vdb grid has bounds");
    let (min, max) = (vec3(&meta["world_min"]), vec3(&meta["world_max"]));
    for a in 0..3 {
        assert!((bounds.min[a] - min[a]).abs() < 1e-4 && (bounds.max[a] - max[a]).abs() < 1e-4, "{name}: {bounds:?}");
    }
    grid
}

#[test]
fn the_validation_blob_as_vdb_is_the_same_grid_in_the_same_box() {
    let grid = check_against_openvdb("blob", "../validation/blob.npy");
    let scenes = validation::load_scenes().unwrap();
    let bounds = grid.domain().unwrap();
    let m = scenes.scenes[0].medium();
    assert_eq!((bounds.min, bounds.max), (m.domain_min, m.domain_max));
}

#[test]
fn the_validation_blob_renders_the_same_from_vdb_as_from_npy() {
    // The `still` flags of a validation scene, and the same with the .vdb and no domain flags:
    // the file's transform must put it in the same box.
    let scenes = validation::load_scenes().unwrap();
    let scene = &scenes.scenes[0];
    let npy = validation::preset(&scenes, scene, true).unwrap();
    let mut flags = validation::still_flags(&scenes, scene, true);
    let at = flags.iter().position(|f| f == "--density-file").unwrap();
    flags[at + 1] = fixture("blob.vdb").display().to_string();
    for name in ["--domain-min", "--domain-max"] {
        let at = flags.iter().position(|f| f == name).unwrap();
        flags.drain(at..at + 2);
    }
    let vdb = cloudscape_suite::cli::still_preset(&flags).unwrap();
    assert_eq!(vdb.domain, npy.domain);
    let a = render_sized(&npy, DebugView::Final, 80, 45);
    let b = render_sized(&vdb, DebugView::Final, 80, 45);
    let lit = a.pixels.iter().filter(|p| p[0] > 1e-3).count();
    assert!(lit > 200, "the blob is not in view: {lit} lit pixels");
    assert!(a.pixels == b.pixels, "the .vdb renders differently from the .npy");
}

#[test]
fn a_sparse_grid_reads_its_tiles_and_inactive_values_as_openvdb_does() {
    let grid = check_against_openvdb("sparse", "sparse.expected.npy");
    let at = |x: u32, y: u32, z: u32| grid.data[((z * grid.size[1] + y) * grid.size[0] + x) as usize];
    // The active box starts at index (0, 0, 0); the active tiles fill 0..16 on each axis.
    assert_eq!(grid.size, [38, 19, 16]);
    assert_eq!(at(3, 9, 14), 0.5, "inside the active tiles");
    assert_eq!(at(37, 3, 11), 0.8, "a single active voxel");
    assert_eq!(at(5, 17, 4), 0.25, "an inactive voxel keeps its value");
    assert_eq!(at(20, 3, 3), 0.0, "the inactive tile region is background");
}

#[test]
fn a_grid_with_a_voxel_size_an_offset_and_half_floats_is_placed_by_its_transform() {
    let grid = check_against_openvdb("offset_half", "offset_half.expected.npy");
    let b = grid.domain().unwrap();
    // Index -6 .. 4 on x at 0.5 m voxels, translated by 100 m: centres 97 .. 102.
    assert_eq!((b.min[0], b.max[0]), (96.75, 102.25));
    // The sphere's centre falls between voxel centres: the largest density is 0.89.
    assert!(grid.max() > 0.85 && grid.max() <= 1.01, "{}", grid.max());
}

#[test]
fn bad_vdb_files_are_errors_naming_the_file_and_the_problem() {
    for (name, expected) in
        [("truncated.vdb", "truncated"), ("levelset.vdb", "level set"), ("vector.vdb", "no scalar grid")]
    {
        let path = fixture(name);
        let err = DensityGrid::load(&path).expect_err(name).to_string();
        assert!(err.contains(expected) && err.contains(&*path.display().to_string()), "{name}: {err}");
    }
    let err = DensityGrid::load(fixture("vector.vdb")).unwrap_err().to_string();
    assert!(err.contains("\"velocity\" (Tree_vec3s_5_4_3)"), "{err}");
    assert!(DensityGrid::from_vdb(b"not a vdb").unwrap_err().to_string().contains("magic"));
    // Over the device's 3D limit: the same error as a .npy's, before the box is allocated.
    let err = DensityGrid::load_with_limit(fixture("blob.vdb"), 40).unwrap_err();
    assert!(matches!(err, cloudscape::Error::VolumeTooLarge { requested: [48, 32, 48], max: 40 }), "{err}");
    // The renderer reports it too, naming the file.
    let gpu = cloudscape_suite::gpu();
    let mut p = cloudscape_suite::test_preset();
    p.density.file = Some(fixture("levelset.vdb"));
    let r = cloudscape::Renderer::new(&gpu.device, &gpu.queue, &p, &cloudscape::RendererDescriptor::new(32, 32));
    let err = r.err().expect("a level set is refused").to_string();
    assert!(err.contains("levelset.vdb") && err.contains("fog volume"), "{err}");
}

#[test]
fn still_places_a_vdb_by_its_transform_or_fits_it_to_the_given_domain() {
    let path = fixture("offset_half.vdb").display().to_string();
    let placed = cloudscape_suite::cli::still_preset(&["--density-file".into(), path.clone()]).unwrap();
    assert_eq!((placed.domain.min, placed.domain.max), ([96.75, -21.25, 2.0], [102.25, -15.75, 6.5]));
    // The camera is framed on it: the target is the box's centre.
    assert_eq!(placed.camera.target, [99.5, -18.5, 4.25]);
    let fitted = cloudscape_suite::cli::still_preset(&[
        "--density-file".into(),
        path,
        "--domain-min".into(),
        "-10,0,-10".into(),
        "--domain-max".into(),
        "10,20,10".into(),
    ])
    .unwrap();
    assert_eq!((fitted.domain.min, fitted.domain.max), ([-10.0, 0.0, -10.0], [10.0, 20.0, 10.0]));
    assert_ne!(fitted.camera.target, placed.camera.target);
}
