//! The command line the inference examples share: `BACKEND` first (auto, ort or tract),
//! then each example's own numbers.

use tmqa_metric::model::ModelSpec;
use tmqa_metric::{BackendChoice, Metric};

/// The arguments after the program's name, the default model loaded on the backend the first
/// one names.
pub struct BenchArgs {
    pub metric: Metric,
    rest: std::iter::Skip<std::env::Args>,
}

impl BenchArgs {
    pub fn parse() -> Self {
        let mut rest = std::env::args().skip(1);
        let backend: BackendChoice = rest
            .next()
            .unwrap_or_else(|| "auto".into())
            .parse()
            .expect("backend: auto, ort or tract");
        let metric = Metric::load(&ModelSpec::DEFAULT, backend).expect("model and backend load");
        Self { metric, rest }
    }

    /// The next argument (`what` it is, for the message when it does not parse), or
    /// `default` when there are no more.
    pub fn next<T: std::str::FromStr>(&mut self, what: &str, default: T) -> T {
        self.rest.next().map_or(default, |a| {
            a.parse()
                .unwrap_or_else(|_| panic!("{what}: cannot read {a:?}"))
        })
    }
}
