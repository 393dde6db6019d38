//! Throughput and latency of the 4-lane AVX2 double-precision operations
//! the pair kernel is made of (multiply, add, divide, square root) on this
//! CPU, in nanoseconds and in cycles of the clock `/proc/cpuinfo` reports.
//! docs/performance.md ("What limits the speed now") sets them against the
//! operations of one contact to give the floor of the kernel's cost.
//!
//! ```sh
//! cargo run --release --example fp_throughput
//! ```
//!
//! Throughput: 8 independent chains of the operation (enough to fill the
//! pipelines); latency: one chain. Medians of 7 repetitions.

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    #[derive(Clone, Copy)]
    pub enum Op {
        Mul,
        Add,
        Div,
        Sqrt,
    }

    /// `n` rounds of `op` on `C` independent 4-lane chains; returns a lane
    /// so that the work is not optimised away.
    #[target_feature(enable = "avx2")]
    pub unsafe fn chains<const C: usize>(op: Op, n: usize) -> f64 {
        let mut x = [_mm256_set1_pd(1.5); C];
        for (k, v) in x.iter_mut().enumerate() {
            *v = _mm256_set1_pd(std::hint::black_box(1.5 + k as f64 * 1e-3));
        }
        // opaque operands, so that no chain is folded at compile time
        let c = _mm256_set1_pd(std::hint::black_box(1.000_000_1));
        let a = _mm256_set1_pd(std::hint::black_box(1e-9));
        for _ in 0..n {
            for v in x.iter_mut() {
                *v = match op {
                    Op::Mul => _mm256_mul_pd(*v, c),
                    Op::Add => _mm256_add_pd(*v, a),
                    Op::Div => _mm256_div_pd(*v, c),
                    Op::Sqrt => _mm256_sqrt_pd(*v),
                };
            }
        }
        let mut out = [0.0f64; 4];
        let mut s = x[0];
        for v in &x[1..] {
            s = _mm256_add_pd(s, *v);
        }
        _mm256_storeu_pd(out.as_mut_ptr(), s);
        out[0]
    }
}

fn clock_ghz() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("cpu MHz"))?;
    let mhz: f64 = line.split(':').nth(1)?.trim().parse().ok()?;
    Some(mhz / 1e3)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[cfg(target_arch = "x86_64")]
fn main() {
    use avx2::{chains, Op};
    if !std::arch::is_x86_feature_detected!("avx2") {
        eprintln!("this CPU has no AVX2");
        std::process::exit(1);
    }
    let ghz = clock_ghz();
    let n = 2_000_000;
    println!(
        "AVX2, 4 doubles per instruction; clock {} (from /proc/cpuinfo)",
        ghz.map_or("unknown".to_string(), |g| format!("{g:.3} GHz"))
    );
    println!("op     throughput ns/instr  cycles/instr   latency ns  cycles");
    let mut sink = 0.0;
    for (name, op) in [
        ("mul", Op::Mul),
        ("add", Op::Add),
        ("div", Op::Div),
        ("sqrt", Op::Sqrt),
    ] {
        let mut run = |chains_of: usize| {
            let reps: Vec<f64> = (0..7)
                .map(|_| {
                    let t = std::time::Instant::now();
                    // SAFETY: AVX2 was detected above
                    sink += unsafe {
                        if chains_of == 8 {
                            chains::<8>(op, n)
                        } else {
                            chains::<1>(op, n)
                        }
                    };
                    t.elapsed().as_secs_f64() * 1e9 / (n * chains_of) as f64
                })
                .collect();
            median(reps)
        };
        let (thr, lat) = (run(8), run(1));
        let cyc = |ns: f64| ghz.map_or("-".to_string(), |g| format!("{:.2}", ns * g));
        println!(
            "{name:6} {thr:20.3} {:>13} {lat:12.3} {:>7}",
            cyc(thr),
            cyc(lat)
        );
    }
    std::hint::black_box(sink);
    println!(
        "(a VM may run above the clock it reports: a multiply's latency is 3 cycles on AMD Zen 3 \
         and 4 on Intel Skylake, which gives the clock the cycles are really counted in)"
    );
}

#[cfg(not(target_arch = "x86_64"))]
fn main() {
    eprintln!("fp_throughput measures AVX2 and needs an x86_64 CPU");
    std::process::exit(1);
}
