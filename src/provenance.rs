//! What made an output: one [`Provenance`] record per process (the build, the kernel that
//! runs, the command line), and per run the hash of its experiment and its seed. Written into
//! `run --json`, the recordings' metadata, study manifests and Python's `Run.summary`; read
//! back by `shepherd provenance`.
//!
//! It holds no time of day and no host name: identical inputs and build still give
//! identical bytes.

use std::collections::BTreeMap;
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

/// The build, the machine's kernel and the command line, and (for one run) the experiment's
/// SHA-256 and seed.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Provenance {
    /// The crate version.
    pub version: String,
    /// The git revision built, or "unknown" outside a checkout.
    pub git_revision: String,
    /// Whether tracked files differed from that revision: "true", "false" or "unknown".
    pub git_dirty: String,
    /// `rustc -V` of the build.
    pub rustc: String,
    /// The target triple.
    pub target: String,
    /// The pair kernel this process runs: avx512, avx2 or portable.
    pub kernel: String,
    /// The operating system and architecture.
    pub os: String,
    /// The process's command line (a Python process: the interpreter's); empty in a
    /// recording's record, which leaves it out.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub command: Vec<String>,
    /// SHA-256 of the experiment's canonical TOML (its values, not its comments).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub experiment_sha256: Option<String>,
    /// The placement seed of the run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}

impl Provenance {
    /// This process's record (made once).
    pub fn process() -> &'static Provenance {
        static ONCE: OnceLock<Provenance> = OnceLock::new();
        ONCE.get_or_init(|| Provenance {
            version: env!("CARGO_PKG_VERSION").into(),
            git_revision: env!("SHEPHERD_GIT_REVISION").into(),
            git_dirty: env!("SHEPHERD_GIT_DIRTY").into(),
            rustc: env!("SHEPHERD_RUSTC").into(),
            target: env!("SHEPHERD_TARGET").into(),
            kernel: crate::model::kernel_name().into(),
            os: format!("{} {}", std::env::consts::OS, std::env::consts::ARCH),
            command: std::env::args().collect(),
            experiment_sha256: None,
            seed: None,
        })
    }

    /// The record of one run of an experiment whose canonical hash is `experiment_sha256`
    /// (and placement seed `seed`, if it has one: a CSV placement has none).
    pub fn of_run(experiment_sha256: String, seed: Option<u64>) -> Provenance {
        Provenance {
            experiment_sha256: Some(experiment_sha256),
            seed,
            ..Provenance::process().clone()
        }
    }

    /// The build's record as a recording's properties, in their order (`shepherd_version`,
    /// the build, the kernel, the OS, then `experiment_sha256` if known: the one given, else
    /// the record's own, so that the process's record serves any run without a copy): all
    /// but the command line, so that the same run made by another command (a thread count,
    /// the Python API) keeps its bytes, and the seed, which a recording keeps among the run's
    /// own keys.
    pub fn to_properties(&self, experiment_sha256: Option<&str>) -> Vec<(&'static str, String)> {
        let mut props = vec![
            ("shepherd_version", self.version.clone()),
            ("git_revision", self.git_revision.clone()),
            ("git_dirty", self.git_dirty.clone()),
            ("rustc", self.rustc.clone()),
            ("target", self.target.clone()),
            ("kernel", self.kernel.clone()),
            ("os", self.os.clone()),
        ];
        if let Some(h) = experiment_sha256.or(self.experiment_sha256.as_deref()) {
            props.push(("experiment_sha256", h.to_string()));
        }
        props
    }

    /// The record a recording's properties hold ([`Provenance::to_properties`], and the
    /// run's `seed`), without a command line; `None` for a recording made before they
    /// held it.
    pub fn from_properties(meta: &BTreeMap<String, String>) -> Option<Provenance> {
        let get = |k: &str| meta.get(k).cloned();
        Some(Provenance {
            version: get("shepherd_version")?,
            git_revision: get("git_revision")?,
            git_dirty: get("git_dirty")?,
            rustc: get("rustc")?,
            target: get("target")?,
            kernel: get("kernel")?,
            os: get("os")?,
            command: Vec::new(),
            experiment_sha256: get("experiment_sha256"),
            seed: get("seed").and_then(|s| s.parse().ok()),
        })
    }

    /// The build in a few words: `0.1.0 3f2a9c1d0b7e (dirty)`.
    pub fn build(&self) -> String {
        let rev: String = self.git_revision.chars().take(12).collect();
        let dirty = match self.git_dirty.as_str() {
            "true" => " (dirty)",
            "unknown" if rev != "unknown" => " (dirty?)",
            _ => "",
        };
        format!("{} {rev}{dirty}", self.version)
    }

    /// Whether `other` came from the same build (version, revision, dirtiness, compiler,
    /// target): the kernel, command and run may differ.
    pub fn same_build(&self, other: &Provenance) -> bool {
        (
            &self.version,
            &self.git_revision,
            &self.git_dirty,
            &self.rustc,
            &self.target,
        ) == (
            &other.version,
            &other.git_revision,
            &other.git_dirty,
            &other.rustc,
            &other.target,
        )
    }

    /// The record as `key: value` lines.
    pub fn text(&self) -> String {
        let mut lines = vec![
            format!("version:           {}", self.version),
            format!("git revision:      {}", self.git_revision),
            format!("git dirty:         {}", self.git_dirty),
            format!("rustc:             {}", self.rustc),
            format!("target:            {}", self.target),
            format!("kernel:            {}", self.kernel),
            format!("os:                {}", self.os),
        ];
        if !self.command.is_empty() {
            lines.push(format!("command:           {}", self.command.join(" ")));
        }
        if let Some(h) = &self.experiment_sha256 {
            lines.push(format!("experiment sha256: {h}"));
        }
        if let Some(s) = self.seed {
            lines.push(format!("seed:              {s}"));
        }
        lines.join("\n")
    }
}

/// SHA-256 of `text`, in hex.
pub fn sha256_hex(text: &str) -> String {
    use sha2::Digest as _;
    let digest = sha2::Sha256::digest(text.as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}
