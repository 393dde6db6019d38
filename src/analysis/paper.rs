//! The paper's runs, published results and the published relations drawn
//! beside ours (SPEC sections 6 and 7). All numbers are dimensionless except
//! `eta_mm` (mm).

/// A transport law of the form of eq. 15, q* = a_q (tau* - tau_c*)^1.5.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransportRelation {
    /// Short identifier (file/column friendly).
    pub key: &'static str,
    /// Name for legends.
    pub name: &'static str,
    /// a_q (dimensionless).
    pub a_q: f64,
    /// tau_c* (dimensionless).
    pub tau_c: f64,
}

impl TransportRelation {
    /// q* at Shields number `tau` (zero below tau_c*).
    pub fn q_star(&self, tau: f64) -> f64 {
        super::stats::eq15(tau, self.a_q, self.tau_c)
    }
}

/// A bed-roughness law of the form of eq. 18, s_eta/d50 = a (tau* - tau_c*)^b.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoughnessRelation {
    /// Short identifier.
    pub key: &'static str,
    /// Name for legends.
    pub name: &'static str,
    /// a_eta (dimensionless).
    pub a_eta: f64,
    /// b_eta (dimensionless).
    pub b_eta: f64,
    /// tau_c* the law is written with.
    pub tau_c: f64,
}

impl RoughnessRelation {
    /// s_eta/d50 at Shields number `tau` (NaN at or below tau_c*).
    pub fn s_hat(&self, tau: f64) -> f64 {
        super::stats::eq18(tau, self.a_eta, self.b_eta, self.tau_c)
    }
}

/// This paper's fit of eq. 15 (Fig. 4a, Table 4).
pub const PAPER_TRANSPORT: TransportRelation = TransportRelation {
    key: "paper",
    name: "Ghasemi et al. (this paper)",
    a_q: 2.59,
    tau_c: 0.051,
};
/// Wong et al. (2007) experiments.
pub const WONG_2007_TRANSPORT: TransportRelation = TransportRelation {
    key: "wong2007",
    name: "Wong et al. 2007",
    a_q: 2.66,
    tau_c: 0.0549,
};
/// Meyer-Peter & Mueller (1948) as corrected by Wong & Parker (2006).
pub const MPM_WONG_PARKER_TRANSPORT: TransportRelation = TransportRelation {
    key: "mpm_wp2006",
    name: "MPM (Wong & Parker 2006)",
    a_q: 3.97,
    tau_c: 0.0495,
};
/// Fernandez Luque & van Beek (1976).
pub const FLVB_1976_TRANSPORT: TransportRelation = TransportRelation {
    key: "flvb1976",
    name: "Fernandez Luque & van Beek 1976",
    a_q: 5.7,
    tau_c: 0.06,
};
/// The four relations of Fig. 4b.
pub const PUBLISHED_TRANSPORT: [TransportRelation; 4] = [
    PAPER_TRANSPORT,
    WONG_2007_TRANSPORT,
    MPM_WONG_PARKER_TRANSPORT,
    FLVB_1976_TRANSPORT,
];

/// This paper's fit of eq. 18 (Fig. 7, Table 4).
pub const PAPER_ROUGHNESS: RoughnessRelation = RoughnessRelation {
    key: "paper",
    name: "Ghasemi et al. (this paper)",
    a_eta: 0.84,
    b_eta: 0.29,
    tau_c: 0.051,
};
/// Wong et al. (2007) experiments (eq. 18 form).
pub const WONG_2007_ROUGHNESS: RoughnessRelation = RoughnessRelation {
    key: "wong2007",
    name: "Wong et al. 2007",
    a_eta: 3.09,
    b_eta: 0.56,
    tau_c: 0.0549,
};

/// Default a_u of eq. 17 and tau_c* for u_th (eq. 17) and eq. 18
/// (dimensionless; defined once, in `laws::transport`).
pub use crate::laws::transport::{A_U, TAU_C_STAR};
/// Brownlie's reference Shields number for the standard grains (SPEC 6).
pub const BROWNLIE_STANDARD: f64 = 0.0529;

/// One row of Table 3 (hatted quantities divided by d50).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table3Row {
    /// Run label.
    pub run: &'static str,
    /// Shields number tau*.
    pub tau_star: f64,
    /// Einstein number q* (= q*_20).
    pub q_star: f64,
    /// Mean bed height eta (mm).
    pub eta_mm: f64,
    /// s_eta / d50.
    pub s_eta_hat: f64,
    /// z~_e / d50 (negative: above the mean bed).
    pub z_e_hat: f64,
    /// s_e / d50.
    pub s_e_hat: f64,
}

/// The paper's Table 3 (tau* from Table 2).
pub const TABLE3: [Table3Row; 7] = [
    row("1", 0.050, 36.38, 0.393, -0.71, 0.255),
    row("2", 0.029, 36.86, 0.353, -0.77, 0.276),
    row("3", 0.033, 36.83, 0.374, -0.73, 0.254),
    row("4", 0.022, 36.38, 0.340, -0.70, 0.238),
    row("5", 0.020, 36.14, 0.330, -0.69, 0.270),
    row("6", 0.016, 36.17, 0.311, -0.62, 0.254),
    row("7", 0.012, 36.18, 0.296, -0.46, 0.281),
];

const fn row(
    run: &'static str,
    q_star: f64,
    eta_mm: f64,
    s_eta_hat: f64,
    z_e_hat: f64,
    s_e_hat: f64,
) -> Table3Row {
    Table3Row {
        run,
        tau_star: table2_tau(run),
        q_star,
        eta_mm,
        s_eta_hat,
        z_e_hat,
        s_e_hat,
    }
}

/// Table 3 row for a run label, if the paper has one.
pub fn table3_row(label: &str) -> Option<&'static Table3Row> {
    TABLE3.iter().find(|r| r.run == label)
}

/// One row of Table 2 (the runs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table2Row {
    /// Run label.
    pub run: &'static str,
    /// Number of particles.
    pub n: usize,
    /// Shields number.
    pub tau_star: f64,
}

/// The paper's Table 2 (all with ks = 3.5 d50, z1 = 2 d50), from its one
/// copy, [`crate::config::PAPER_TABLE2`] (which the `paper-*` presets use).
pub fn table2() -> impl Iterator<Item = Table2Row> {
    crate::config::PAPER_TABLE2
        .iter()
        .map(|&(run, n, tau_star)| Table2Row { run, n, tau_star })
}

/// tau* of a run of Table 2 (compile-time error for a label not in it).
const fn table2_tau(label: &str) -> f64 {
    let t = crate::config::PAPER_TABLE2;
    let mut i = 0;
    while i < t.len() {
        let (a, b) = (t[i].0.as_bytes(), label.as_bytes());
        if a.len() == b.len() {
            let mut k = 0;
            while k < a.len() && a[k] == b[k] {
                k += 1;
            }
            if k == a.len() {
                return t[i].2;
            }
        }
        i += 1;
    }
    panic!("run label not in Table 2")
}

/// Table 4: fitted constants (this paper's simulations).
pub const TABLE4_SIM: (f64, f64, f64, f64) = (2.59, 0.051, 0.84, 0.29);
/// Table 4: Wong et al. (2007) experiments (the paper prints tau_c* as 0.55
/// and 0.51, a misprint for 0.0549 and 0.051).
pub const TABLE4_EXP: (f64, f64, f64, f64) = (2.66, 0.0549, 3.09, 0.56);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table3_tau_star_is_table2s() {
        let t2: Vec<Table2Row> = table2().collect();
        assert_eq!(t2.len(), 9);
        assert_eq!((t2[3].run, t2[3].n, t2[3].tau_star), ("3a", 10000, 0.1044));
        // the values printed in the paper's Table 3
        let printed = [0.1193, 0.1052, 0.1044, 0.0915, 0.0908, 0.0844, 0.0757];
        for (r, p) in TABLE3.iter().zip(printed) {
            assert_eq!(r.tau_star, p, "run {}", r.run);
        }
    }
}
