//! How many worker threads a command uses: `--threads`, else
//! `BEDLOAD_THREADS`, else `RAYON_NUM_THREADS`, else `SLURM_CPUS_PER_TASK`
//! (inside a SLURM job: the CPUs it was given), else every core of the
//! machine. The count is recorded in each run's manifest (`threads`).

use bedload::error::InputError;

/// The environment variables read, in order of precedence.
pub const VARS: [&str; 3] = [
    "BEDLOAD_THREADS",
    "RAYON_NUM_THREADS",
    "SLURM_CPUS_PER_TASK",
];

/// The thread count and where it came from (`--threads`, a variable's
/// name, or `all cores`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Threads {
    pub n: usize,
    pub source: &'static str,
}

/// Choose with `get` reading the environment (testable).
pub fn choose_with(
    flag: Option<usize>,
    get: &dyn Fn(&str) -> Option<String>,
    cores: usize,
) -> Result<Threads, InputError> {
    if let Some(n) = flag {
        if n == 0 {
            return Err(InputError::Other("--threads must be >= 1".into()));
        }
        return Ok(Threads {
            n,
            source: "--threads",
        });
    }
    for var in VARS {
        let Some(v) = get(var).filter(|v| !v.trim().is_empty()) else {
            continue;
        };
        return match v.trim().parse::<usize>() {
            Ok(n) if n >= 1 => Ok(Threads { n, source: var }),
            _ => Err(InputError::Other(format!(
                "{var} = `{v}` must be a whole number >= 1 (the threads to use), or unset"
            ))),
        };
    }
    Ok(Threads {
        n: cores.max(1),
        source: "all cores",
    })
}

/// Choose from `--threads` and this process's environment.
pub fn choose(flag: Option<usize>) -> Result<Threads, InputError> {
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    choose_with(flag, &|k| std::env::var(k).ok(), cores)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let m: Vec<(String, String)> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| m.iter().find(|(a, _)| a == k).map(|(_, v)| v.clone())
    }

    #[test]
    fn precedence_flag_then_variables_then_cores() {
        let all = env(&[
            ("BEDLOAD_THREADS", "3"),
            ("RAYON_NUM_THREADS", "5"),
            ("SLURM_CPUS_PER_TASK", "7"),
        ]);
        let t = |f, e: &dyn Fn(&str) -> Option<String>| choose_with(f, e, 16).unwrap();
        assert_eq!(t(Some(2), &all).n, 2);
        assert_eq!(
            t(None, &all),
            Threads {
                n: 3,
                source: "BEDLOAD_THREADS"
            }
        );
        let e = env(&[("RAYON_NUM_THREADS", "5"), ("SLURM_CPUS_PER_TASK", "7")]);
        assert_eq!(t(None, &e).n, 5);
        let e = env(&[("BEDLOAD_THREADS", " "), ("SLURM_CPUS_PER_TASK", "7")]);
        assert_eq!(
            t(None, &e),
            Threads {
                n: 7,
                source: "SLURM_CPUS_PER_TASK"
            }
        );
        assert_eq!(
            t(None, &env(&[])),
            Threads {
                n: 16,
                source: "all cores"
            }
        );
    }

    #[test]
    fn bad_values_name_their_source() {
        let e = choose_with(None, &env(&[("BEDLOAD_THREADS", "four")]), 4).unwrap_err();
        assert!(e.to_string().contains("BEDLOAD_THREADS"), "{e}");
        let e = choose_with(None, &env(&[("SLURM_CPUS_PER_TASK", "0")]), 4).unwrap_err();
        assert!(e.to_string().contains("SLURM_CPUS_PER_TASK"), "{e}");
        let e = choose_with(Some(0), &env(&[]), 4).unwrap_err();
        assert!(e.to_string().contains("--threads"), "{e}");
    }
}
