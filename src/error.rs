//! The library's error type: every failure names the input and what is wrong with it.

use std::path::PathBuf;

/// Everything that can go wrong inside the toolkit.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The MuJoCo library that was loaded is not the version mujoco-rs was built for.
    #[error(
        "MuJoCo version mismatch: the loaded library is {linked}, but ngdf is built against {expected}; \
         run `scripts/setup-mujoco.sh` from the repository root, then rebuild"
    )]
    MujocoVersion {
        /// Version reported by the loaded library.
        linked: String,
        /// Version the bindings were generated for.
        expected: String,
    },

    /// MuJoCo refused a model description.
    #[error("could not load MJCF {origin}: {message}")]
    Mjcf {
        /// Where the MJCF came from: a file path or a description of a built-in string.
        origin: String,
        /// MuJoCo's own message, which names the element and the fault.
        message: String,
    },

    /// A named object (body, joint, site, actuator, ...) is not in a model.
    #[error("{kind} `{name}` not found in {origin}")]
    NotFound {
        /// What sort of object was looked up.
        kind: &'static str,
        /// The name that was asked for.
        name: String,
        /// The model or file it was looked up in.
        origin: String,
    },

    /// Inverse kinematics found no configuration that reaches a pose.
    #[error("pose unreachable: {detail}")]
    IkUnreachable {
        /// How far off the best attempt stayed, which joints limited it, and the reach.
        detail: String,
    },

    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },

    /// A tensor computation failed in candle (shapes, devices, a file of tensors).
    #[error("tensor computation ({what}): {source}")]
    Tensor {
        /// The computation or file concerned.
        what: String,
        /// candle's error.
        #[source]
        source: candle_core::Error,
    },

    /// Polars could not build, read or write a table.
    #[error("{what}: {source}")]
    Table {
        /// The table or file concerned.
        what: String,
        /// Polars' error.
        #[source]
        source: polars::error::PolarsError,
    },

    /// A JSON file or value could not be read or written.
    #[error("{what}: {source}")]
    Json {
        /// The file or value concerned.
        what: String,
        /// serde_json's error (it names line and column).
        #[source]
        source: serde_json::Error,
    },

    /// A training run's loss left the range a learning run stays in: not an input's fault.
    #[error("training diverged: {detail}")]
    Diverged {
        /// When, by how much, and what is kept.
        detail: String,
    },

    /// A training run whose network does not beat the constant predictor: collapsed.
    #[error("training is not learning: {detail}")]
    NotLearning {
        /// The losses, the epoch, what was kept and what to try.
        detail: String,
    },

    /// A config (TOML) could not be parsed, or a field has the wrong kind or name.
    #[error("{what}: {detail}")]
    Config {
        /// The config concerned ("config PATH", "Table I config PATH", ...).
        what: String,
        /// Line, column, the parser's message and the offending text (cut to 80 characters).
        detail: String,
    },

    /// An artifact or input is not the one a later stage was made from (a hash differs): rebuild
    /// the later stage, or point it at the right one.
    #[error("stale {what}: {detail}")]
    Stale {
        /// The artifact or input concerned ("encoder PATH", "grasp table PATH", ...).
        what: String,
        /// What it was expected to be, and what to do.
        detail: String,
    },

    /// A folder is being written by another process (its `.lock` is held).
    #[error(
        "folder {} is being written by another process (its .lock is held); wait for it, or choose another folder",
        path.display()
    )]
    Locked {
        /// The folder.
        path: PathBuf,
    },

    /// A computation left the finite numbers (a simulation, an optimiser, a network's output):
    /// not an input's fault, though an input may have led there.
    #[error("numerical failure in {what}: {detail}")]
    Numerical {
        /// The computation concerned.
        what: String,
        /// Where (step, iteration, sample) and what became of it.
        detail: String,
    },

    /// A library outside the chosen stack's typed errors failed (Rerun's stream, the STL
    /// writer, a thread pool, a distribution): its own error kept as the source.
    #[error("{what}: {source}")]
    External {
        /// What was being done.
        what: String,
        /// The library's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },

    /// An argument is outside what the function accepts.
    #[error("invalid {name}: {reason}")]
    InvalidInput {
        /// The argument or input concerned.
        name: String,
        /// Why it was refused.
        reason: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An [`Error::InvalidInput`] for argument `name`.
    pub fn invalid(name: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidInput { name: name.into(), reason: reason.into() }
    }

    /// `Ok` when `value` is a finite number in `lo..=hi`; else an [`Error::InvalidInput`] naming
    /// `what`, the value and the range in `unit`, with `sense` (what the range is, in the world:
    /// "the original's servo lag is 0.1 s"). The one check of a physical or numerical setting's
    /// sense, so that every such refusal reads alike.
    pub fn within(
        what: impl Into<String>,
        value: f64,
        (lo, hi): (f64, f64),
        unit: &str,
        sense: &str,
    ) -> Result<()> {
        if value.is_finite() && (lo..=hi).contains(&value) {
            return Ok(());
        }
        let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
        Err(Error::invalid(what, format!("{value:?}{unit} is not in {lo:?}..={hi:?}{unit} ({sense})")))
    }

    /// `Ok` when the count `value` is in `lo..=hi`; else an [`Error::InvalidInput`] naming `what`,
    /// the value and the range, with `sense` (why the bound is where it is, with the cost it
    /// spares: "a level set converges in 3000 steps"). [`Error::within`]'s twin for sizes and
    /// counts, so that every size a flag or config gives has an upper bound that reads alike.
    pub fn count_within(
        what: impl Into<String>,
        value: u64,
        (lo, hi): (u64, u64),
        sense: &str,
    ) -> Result<()> {
        if (lo..=hi).contains(&value) {
            return Ok(());
        }
        Err(Error::invalid(what, format!("{value} is not in {lo}..={hi} ({sense})")))
    }

    /// An [`Error::Table`] for table `what`.
    pub fn table(what: impl Into<String>) -> impl FnOnce(polars::error::PolarsError) -> Self {
        let what = what.into();
        move |source| Error::Table { what, source }
    }

    /// An [`Error::Json`] for file or value `what`.
    pub fn json(what: impl Into<String>) -> impl FnOnce(serde_json::Error) -> Self {
        let what = what.into();
        move |source| Error::Json { what, source }
    }

    /// An [`Error::Numerical`] in computation `what`.
    pub fn numerical(what: impl Into<String>, detail: impl Into<String>) -> Self {
        Error::Numerical { what: what.into(), detail: detail.into() }
    }

    /// An [`Error::Stale`] for artifact or input `what`.
    pub fn stale(what: impl Into<String>, detail: impl Into<String>) -> Self {
        Error::Stale { what: what.into(), detail: detail.into() }
    }

    /// An [`Error::External`] for what was being done, keeping the library's error.
    pub fn external<E: std::error::Error + Send + Sync + 'static>(
        what: impl Into<String>,
    ) -> impl FnOnce(E) -> Self {
        let what = what.into();
        move |source| Error::External { what, source: Box::new(source) }
    }

    /// An [`Error::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
}
