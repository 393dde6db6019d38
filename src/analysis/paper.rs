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

/// The paper's Table 3.
pub const TABLE3: [Table3Row; 7] = [
    row("1", 0.1193, 0.050, 36.38, 0.393, -0.71, 0.255),
    row("2", 0.1052, 0.029, 36.86, 0.353, -0.77, 0.276),
    row("3", 0.1044, 0.033, 36.83, 0.374, -0.73, 0.254),
    row("4", 0.0915, 0.022, 36.38, 0.340, -0.70, 0.238),
    row("5", 0.0908, 0.020, 36.14, 0.330, -0.69, 0.270),
    row("6", 0.0844, 0.016, 36.17, 0.311, -0.62, 0.254),
    row("7", 0.0757, 0.012, 36.18, 0.296, -0.46, 0.281),
];

const fn row(
    run: &'static str,
    tau_star: f64,
    q_star: f64,
    eta_mm: f64,
    s_eta_hat: f64,
    z_e_hat: f64,
    s_e_hat: f64,
) -> Table3Row {
    Table3Row {
        run,
        tau_star,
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

/// The paper's Table 2 (all with ks = 3.5 d50, z1 = 2 d50).
pub const TABLE2: [Table2Row; 9] = [
    Table2Row {
        run: "1",
        n: 3000,
        tau_star: 0.1193,
    },
    Table2Row {
        run: "2",
        n: 3000,
        tau_star: 0.1052,
    },
    Table2Row {
        run: "3",
        n: 3000,
        tau_star: 0.1044,
    },
    Table2Row {
        run: "3a",
        n: 10000,
        tau_star: 0.1044,
    },
    Table2Row {
        run: "3b",
        n: 15000,
        tau_star: 0.1044,
    },
    Table2Row {
        run: "4",
        n: 3000,
        tau_star: 0.0915,
    },
    Table2Row {
        run: "5",
        n: 3000,
        tau_star: 0.0908,
    },
    Table2Row {
        run: "6",
        n: 3000,
        tau_star: 0.0844,
    },
    Table2Row {
        run: "7",
        n: 3000,
        tau_star: 0.0757,
    },
];

/// Table 4: fitted constants (this paper's simulations).
pub const TABLE4_SIM: (f64, f64, f64, f64) = (2.59, 0.051, 0.84, 0.29);
/// Table 4: Wong et al. (2007) experiments (the paper prints tau_c* as 0.55
/// and 0.51, a misprint for 0.0549 and 0.051).
pub const TABLE4_EXP: (f64, f64, f64, f64) = (2.66, 0.0549, 3.09, 0.56);
