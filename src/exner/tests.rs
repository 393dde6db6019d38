use super::*;

/// Closures in units of d50 and seconds resembling paper run 3
/// (s_eta = 0.37, z~_e = -0.73, s_e = 0.25; E and V_b of order those of
/// the DEM runs).
fn paper_like() -> Closures {
    Closures {
        p_eta: Density::Gaussian {
            mean: 0.0,
            std: 0.37,
        },
        p_e: Density::Gaussian {
            mean: -0.73,
            std: 0.25,
        },
        entrainment_rate: 0.02,
        solid_fraction: 0.6,
        transport_volume: 0.05,
    }
}

/// Tracers in the top layer: F = 1 above z~ = 1, 0 below; all transported
/// grains are tracers.
fn layer(m: &Model) -> TracerState {
    TracerState {
        f: m.centres()
            .iter()
            .map(|&z| if z < 1.0 { 1.0 } else { 0.0 })
            .collect(),
        f_b: 1.0,
    }
}

#[test]
fn densities_integrate_consistently() {
    let tab = Density::Tabulated {
        z: vec![-1.0, 0.0, 0.5, 2.0],
        p: vec![0.0, 2.0, 1.0, 0.0],
    };
    for d in [
        Density::Gaussian {
            mean: 0.3,
            std: 0.4,
        },
        Density::Laplace {
            offset: -0.2,
            scale: 0.3,
        },
        tab,
    ] {
        d.validate("test").unwrap();
        assert!((d.cdf(50.0) - 1.0).abs() < 1e-12);
        assert!(d.cdf(-50.0) < 1e-12);
        // G' = cdf and cdf' = pdf (central differences)
        for x in [-0.9, -0.25, 0.1, 0.7, 1.5] {
            let h = 1e-5;
            let dg = (d.cdf_integral(x + h) - d.cdf_integral(x - h)) / (2.0 * h);
            let dc = (d.cdf(x + h) - d.cdf(x - h)) / (2.0 * h);
            assert!(
                (dg - d.cdf(x)).abs() < 1e-7,
                "{d:?} at {x}: {dg} vs {}",
                d.cdf(x)
            );
            assert!(
                (dc - d.pdf(x)).abs() < 1e-5,
                "{d:?} at {x}: {dc} vs {}",
                d.pdf(x)
            );
        }
    }
}

#[test]
fn bad_closures_are_refused() {
    let mut c = paper_like();
    c.solid_fraction = 1.5;
    assert!(Model::new(&c, -3.0, 6.0, 90).is_err());
    let mut c = paper_like();
    c.p_e = Density::Gaussian {
        mean: 0.0,
        std: -1.0,
    };
    assert!(Model::new(&c, -3.0, 6.0, 90).is_err());
    // p_e entirely outside the domain
    let mut c = paper_like();
    c.p_e = Density::Laplace {
        offset: -1000.0,
        scale: 0.1,
    };
    assert!(Model::new(&c, -3.0, 6.0, 90).is_err());
    assert!(Model::new(&paper_like(), 1.0, 1.0, 90).is_err());
}

#[test]
fn total_tracer_is_conserved_to_round_off() {
    for theta in [0.5, 1.0] {
        for dt in [1e-3, 1.0, 1e3] {
            let m = Model::new(&paper_like(), -3.0, 6.0, 270).unwrap();
            let mut s = layer(&m);
            let m0 = m.total(&s);
            for _ in 0..200 {
                m.step(&mut s, dt, theta);
            }
            // round-off: a few ulps per step
            let rel = (m.total(&s) - m0).abs() / m0;
            assert!(
                rel < 200.0 * 1e-14,
                "theta {theta}, dt {dt}: relative change {rel}"
            );
        }
    }
    // and without a transport reservoir
    let mut c = paper_like();
    c.transport_volume = 0.0;
    let m = Model::new(&c, -3.0, 6.0, 270).unwrap();
    let mut s = layer(&m);
    let m0 = m.total(&s);
    for _ in 0..200 {
        m.step(&mut s, 0.5, 1.0);
    }
    assert!((m.total(&s) - m0).abs() / m0 < 1e-13);
}

#[test]
fn a_uniform_profile_stays_uniform() {
    for theta in [0.5, 1.0] {
        let m = Model::new(&paper_like(), -3.0, 6.0, 180).unwrap();
        let s0 = TracerState {
            f: vec![0.37; m.cells()],
            f_b: 0.37,
        };
        let out = m.solve(&s0, 0.0, &[1.0, 10.0, 100.0], 0.05, theta).unwrap();
        for s in out {
            assert!((s.f_b - 0.37).abs() < 1e-14);
            for f in s.f {
                assert!((f - 0.37).abs() < 1e-14, "{f}");
            }
        }
    }
}

#[test]
fn backward_euler_keeps_fractions_in_range_for_any_step() {
    let m = Model::new(&paper_like(), -3.0, 6.0, 180).unwrap();
    let mut s = layer(&m);
    for dt in [1e-2, 1e2, 1e6] {
        m.step(&mut s, dt, 1.0);
        assert!(s.f.iter().all(|f| (0.0..=1.0).contains(f)));
        assert!((0.0..=1.0).contains(&s.f_b));
    }
}

/// P_s = 1 and p_e = 1/L over the whole domain [0, L]: every depth
/// exchanges at the rate k = E / (c_b L); deviations from the mean decay
/// as exp(-k t), and the mean relaxes to the reservoir at k + E / V_b.
#[test]
fn uniform_band_matches_the_closed_form() {
    let l = 2.0;
    let c = Closures {
        // the surface always lies above the domain: P_s = 1 in [0, L]
        p_eta: Density::Tabulated {
            z: vec![-2.0, -1.0],
            p: vec![1.0, 1.0],
        },
        p_e: Density::Tabulated {
            z: vec![0.0, l],
            p: vec![1.0, 1.0],
        },
        entrainment_rate: 0.3,
        solid_fraction: 0.6,
        transport_volume: 0.2,
    };
    let m = Model::new(&c, 0.0, l, 40).unwrap();
    let x = m.centres();
    let f0: Vec<f64> = x.iter().map(|z| z / l).collect();
    let s0 = TracerState {
        f: f0.clone(),
        f_b: 0.9,
    };
    let (e, cb, vb) = (c.entrainment_rate, c.solid_fraction, c.transport_volume);
    let k = e / (cb * l);
    let sed = cb * l;
    let mean0 = f0.iter().sum::<f64>() / f0.len() as f64;
    let finf = (sed * mean0 + vb * s0.f_b) / (sed + vb);
    let d0 = mean0 - s0.f_b;
    let times = [0.5, 2.0, 8.0, 20.0];
    let out = m.solve(&s0, 0.0, &times, 1e-3, 0.5).unwrap();
    for (t, s) in times.iter().zip(&out) {
        let d = d0 * (-(k + e / vb) * t).exp();
        let mean = finf + vb * d / (sed + vb);
        assert!((s.f_b - (mean - d)).abs() < 1e-7, "t = {t}: f_b {}", s.f_b);
        for (i, f) in s.f.iter().enumerate() {
            let exact = mean + (f0[i] - mean0) * (-k * t).exp();
            assert!(
                (f - exact).abs() < 1e-7,
                "t = {t}, cell {i}: {f} vs {exact}"
            );
        }
    }
    // and the same band without a reservoir: pure exponential relaxation
    // to the initial mean
    let c0 = Closures {
        transport_volume: 0.0,
        ..c
    };
    let m = Model::new(&c0, 0.0, l, 40).unwrap();
    let out = m.solve(&s0, 0.0, &times, 1e-3, 0.5).unwrap();
    for (t, s) in times.iter().zip(&out) {
        for (i, f) in s.f.iter().enumerate() {
            let exact = mean0 + (f0[i] - mean0) * (-k * t).exp();
            assert!(
                (f - exact).abs() < 1e-7,
                "t = {t}, cell {i}: {f} vs {exact}"
            );
        }
    }
}

/// Max-norm difference of two profiles.
fn dist(a: &TracerState, b: &TracerState) -> f64 {
    a.f.iter()
        .zip(&b.f)
        .map(|(x, y)| (x - y).abs())
        .fold((a.f_b - b.f_b).abs(), f64::max)
}

#[test]
fn time_stepping_converges_at_the_scheme_order() {
    // a domain where the fastest exchange, k dt, stays moderate
    let m = Model::new(&paper_like(), -1.0, 4.0, 100).unwrap();
    // tracers in the band 0 <= z~ < 1 only, none in transport
    let s0 = TracerState {
        f: m.centres()
            .iter()
            .map(|&z| if (0.0..1.0).contains(&z) { 1.0 } else { 0.0 })
            .collect(),
        f_b: 0.0,
    };
    let t = 5.0;
    for (theta, order) in [(1.0, 1.0), (0.5, 2.0)] {
        let reference = m.solve(&s0, 0.0, &[t], t / 20480.0, 0.5).unwrap();
        let err: Vec<f64> = [80.0, 160.0, 320.0]
            .iter()
            .map(|n| {
                dist(
                    &m.solve(&s0, 0.0, &[t], t / n, theta).unwrap()[0],
                    &reference[0],
                )
            })
            .collect();
        for w in err.windows(2) {
            let p = (w[0] / w[1]).log2();
            assert!(
                (p - order).abs() < 0.15,
                "theta {theta}: observed order {p} (errors {err:?})"
            );
        }
    }
}

#[test]
fn space_discretisation_converges_at_second_order() {
    // smooth initial profile; d50-thick output bins on integer edges
    let bins: Vec<f64> = (-2..=6).map(f64::from).collect();
    let run = |cells: usize| -> Vec<f64> {
        let m = Model::new(&paper_like(), -2.0, 6.0, cells).unwrap();
        let s0 = TracerState {
            f: m.centres()
                .iter()
                .map(|&z| 0.5 * (1.0 - (2.0 * (z - 0.3)).tanh()))
                .collect(),
            f_b: 0.8,
        };
        let s = m.solve(&s0, 0.0, &[10.0], 2e-3, 0.5).unwrap();
        m.bin_average(&s[0].f, &bins)
            .into_iter()
            .map(|v| v.unwrap())
            .collect()
    };
    let u: Vec<Vec<f64>> = [40, 80, 160, 320].into_iter().map(run).collect();
    let d = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    let e: Vec<f64> = u.windows(2).map(|w| d(&w[0], &w[1])).collect();
    for w in e.windows(2) {
        let p = (w[0] / w[1]).log2();
        assert!(
            (p - 2.0).abs() < 0.2,
            "observed order {p} (differences {e:?})"
        );
    }
}

#[test]
fn bins_round_trip() {
    let m = Model::new(&paper_like(), -3.0, 6.0, 90).unwrap();
    let bins: Vec<f64> = (-3..=6).map(f64::from).collect();
    let vals: Vec<f64> = (0..9).map(|i| i as f64 / 8.0).collect();
    let f = m.from_bins(&bins, &vals, (1.0, 0.0));
    let back = m.bin_average(&f, &bins);
    for (a, b) in vals.iter().zip(back) {
        assert!((a - b.unwrap()).abs() < 1e-12);
    }
}
