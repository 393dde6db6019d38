//! The standard settled bed: 3000 grains, fill, settle, roughen.

use bedload::config::Config;
use bedload::protocol::run::{self, RunOptions, Silent};
use bedload::protocol::setup::read_particle_csv;

#[test]
fn settled_3000_grain_bed_has_plausible_packing_and_height() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = Config::load("demo", &["time.spinup=0".into(), "time.duration=0".into()]).unwrap();
    let s = run::run(&cfg, dir.path(), &RunOptions::default(), &mut Silent).unwrap();
    let bed = read_particle_csv(&dir.path().join("bed.csv")).unwrap();
    assert_eq!(bed.pos.len(), 3000);
    // at rest: the settle criterion
    let ke: f64 = (0..3000)
        .map(|i| {
            0.5 * 2650.0 * std::f64::consts::PI / 6.0
                * bed.diameter[i].powi(3)
                * bed.vel[i].length_squared()
        })
        .sum();
    assert!(ke / 3000.0 < 2e-9, "{ke}");
    // one roughness layer on the wall: the wall area over a grain's
    // footprint (0.02975 m^2 / (pi/4 d50^2) = 751) times a monolayer
    // coverage of 0.5-0.9
    let fixed = bed.fixed.iter().filter(|&&f| f).count();
    assert!((375..=680).contains(&fixed), "{fixed} fixed grains");
    // solid fraction of the bulk (from 1 d50 above the wall to 1.5 d50 below
    // the highest tops, so about 1 d50 below the mean surface): random packing
    // of near-monodisperse spheres, 0.55-0.66
    let d50 = 7.1e-3;
    let (z0, z1) = (d50, s.z_bed - 1.5 * d50);
    assert!(z1 - z0 > 1.5 * d50, "bed too thin: z_bed = {}", s.z_bed);
    // volume of each sphere inside the slab (spherical caps)
    let cap = |r: f64, h: f64| std::f64::consts::PI * h * h * (3.0 * r - h) / 3.0;
    let vol_in = |z: f64, r: f64| {
        let part_below = |zc: f64| {
            // volume of the sphere below height zc
            let h = (zc - (z - r)).clamp(0.0, 2.0 * r);
            if h <= r {
                cap(r, h)
            } else {
                4.0 / 3.0 * std::f64::consts::PI * r.powi(3) - cap(r, 2.0 * r - h)
            }
        };
        part_below(z1) - part_below(z0)
    };
    let solid: f64 = (0..3000)
        .map(|i| vol_in(bed.pos[i].z, 0.5 * bed.diameter[i]))
        .sum();
    let phi = solid / (0.350 * 0.085 * (z1 - z0));
    assert!((0.55..=0.66).contains(&phi), "solid fraction {phi}");
    // thickness: the grains' solid volume over phi times the area is the
    // packed thickness, 22 mm of solid (3000 grains drawn by number with
    // median 7.1 mm: E[d^3] = d50^3 exp(4.5 ln^2 1.2) before the cut) so
    // 33-40 mm for phi 0.66-0.55 (the paper's bed is about 36.8 mm thick,
    // 5 d50); the tracker's bed level (mean of 5 bin maxima of the grain
    // tops) lies between that and one d50 above it
    let v_all: f64 = bed
        .diameter
        .iter()
        .map(|d| std::f64::consts::PI / 6.0 * d.powi(3))
        .sum();
    let area = 0.350 * 0.085;
    assert!(
        (v_all / area - 0.0219).abs() < 0.0005,
        "solid {} m",
        v_all / area
    );
    let (lo, hi) = (v_all / (0.66 * area), v_all / (0.55 * area) + d50);
    assert!(
        s.z_bed > lo && s.z_bed < hi,
        "z_bed = {} outside [{lo}, {hi}]",
        s.z_bed
    );
}

/// `settle.order`: the slab and Morton renumberings of the settled grains
/// are only renumberings. The settle phase runs in the fill's order either
/// way, so each bed holds exactly the rows of the `fill` bed, byte for
/// byte, and in the order it names (cells of the largest diameter): sorting
/// it again leaves it as it is.
#[test]
fn each_bed_order_renumbers_the_settled_bed_and_changes_nothing_else() {
    let bed_of = |order: &str| {
        let dir = tempfile::tempdir().unwrap();
        let cfg = Config::load(
            "demo",
            &[
                "particles.n=300".into(),
                "domain.lx=0.06".into(),
                "domain.ly=0.04".into(),
                "settle.min_time=0.1".into(),
                format!("settle.order=\"{order}\""),
            ],
        )
        .unwrap();
        let opts = RunOptions {
            stop_after_bed: true,
            ..Default::default()
        };
        // stopping after the bed reports the run as interrupted
        assert!(run::run(&cfg, dir.path(), &opts, &mut Silent).is_err());
        let text = std::fs::read_to_string(dir.path().join("bed.csv")).unwrap();
        (
            text,
            read_particle_csv(&dir.path().join("bed.csv")).unwrap(),
        )
    };
    let (fill, _) = bed_of("fill");
    let rows = |t: &str| {
        let mut v: Vec<String> = t.lines().map(String::from).collect();
        v.sort();
        v
    };
    type Order = fn(&[glam::DVec3], f64, f64, f64) -> Vec<usize>;
    let orders: [(&str, Order); 2] = [
        ("morton", bedload::engine::neighbor::morton_order),
        ("slabs", bedload::engine::neighbor::slab_order),
    ];
    let mut beds = vec![];
    for (name, order_of) in orders {
        let (bed, set) = bed_of(name);
        assert_ne!(fill, bed, "{name}: the order changed");
        assert_eq!(
            rows(&fill),
            rows(&bed),
            "{name}: the same grains, rows moved"
        );
        let cell = set.diameter.iter().cloned().fold(0.0, f64::max);
        let order = order_of(&set.pos, cell, 0.06, 0.04);
        assert!(
            order.iter().enumerate().all(|(k, &i)| k == i),
            "{name}: in its order"
        );
        beds.push(bed);
    }
    assert_ne!(beds[0], beds[1], "slabs are not the Morton curve");
    // slabs are the default
    let cfg = Config::load("demo", &[]).unwrap();
    assert_eq!(cfg.settle.order, bedload::config::BedOrder::Slabs);
}

/// A settled scene keeps the order its file gives, whatever `settle.order`
/// says: two grains resting on the wall, the first at large x, which the
/// Morton curve would put second.
#[test]
fn a_settled_scene_keeps_its_order() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("two.csv");
    std::fs::write(
        &scene,
        "x,y,z,d,vx,vy,vz,wx,wy,wz,fixed\n\
         0.05,0.02,0.004,0.008,0,0,0,0,0,0,0\n\
         0.01,0.02,0.003,0.006,0,0,0,0,0,0,0\n",
    )
    .unwrap();
    let cfg = Config::load(
        "demo",
        &[
            format!("particles.initial=\"{}\"", scene.display()),
            "particles.n=2".into(),
            "domain.lx=0.06".into(),
            "domain.ly=0.04".into(),
            "settle.enabled=true".into(),
            "settle.min_time=0.05".into(),
            "settle.roughen=false".into(),
            "settle.order=\"morton\"".into(),
        ],
    )
    .unwrap();
    let opts = RunOptions {
        stop_after_bed: true,
        ..Default::default()
    };
    assert!(run::run(&cfg, &dir.path().join("run"), &opts, &mut Silent).is_err());
    let bed = read_particle_csv(&dir.path().join("run/bed.csv")).unwrap();
    assert_eq!(bed.diameter, vec![0.008, 0.006], "the scene's order");
    assert!(bed.pos[0].x > bed.pos[1].x);
}
