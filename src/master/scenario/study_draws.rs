//! The runs of a scenario's study: every run's drawn values ([`Scenario::study_draws`]) and
//! the scenario of one run ([`Scenario::study_run`]).
//!
//! Owns: the seeding (stream `k` of ChaCha8 for run `k`) and the range check of every draw
//! before anything runs. Must not touch: the study's own rules (`study_check`) nor run or
//! judge anything (`study::monte_carlo` does).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::error::ScenarioError;
use super::format::Scenario;
use super::study_table::{MAX_RUNS, Study};
use super::value::ScalarValue;
use crate::fmu::ModelDescription;

impl Scenario {
    /// Every run's drawn values, in the order of [`Study::vary`]: run `k` draws from
    /// stream `k` of ChaCha8 seeded with the study's seed, so a run's values depend only on
    /// the seed, its index and the table. Each value is checked against its variable's
    /// range before anything runs (a run that draws out of range fails the study, naming
    /// the run, the value and the line). `runs` overrides `[study] runs`.
    pub fn study_draws(
        &self,
        models: &[(&str, &ModelDescription)],
        runs: Option<usize>,
    ) -> Result<(Study, Vec<Vec<ScalarValue>>), ScenarioError> {
        let Some(mut study) = self.study()? else {
            return Err(self.invalid(
                "",
                "study",
                "the scenario has no [study] table (runs, seed, [study.vary], [study.pass]): see docs/studies.md"
                    .into(),
            ));
        };
        self.check_models(models)?;
        if let Some(n) = runs {
            if n == 0 || n as i64 > MAX_RUNS {
                return Err(self.invalid(
                    "study.runs",
                    "runs",
                    format!("{n} runs: a study needs 1 to {MAX_RUNS} runs"),
                ));
            }
            study.runs = n;
        }
        let model_of = |inst: &str| models.iter().find(|(n, _)| *n == inst).map(|(_, m)| *m);
        let vars: Vec<_> = study
            .vary
            .iter()
            .map(|v| {
                let md = model_of(&v.key.instance).expect("checked");
                let var = md.variables.iter().find(|x| x.name == v.key.variable).expect("checked");
                (var, self.nominal(&v.key, var).unwrap_or(f64::NAN))
            })
            .collect();
        let mut draws = Vec::with_capacity(study.runs);
        for k in 0..study.runs {
            let mut rng = ChaCha8Rng::seed_from_u64(study.seed);
            rng.set_stream(k as u64);
            let mut values = Vec::with_capacity(vars.len());
            for (v, (var, nominal)) in study.vary.iter().zip(&vars) {
                let x = v.distribution.draw(&mut rng, *nominal);
                let path = format!("study.vary.{}", v.key);
                self.check_value(&path, &v.key, var, &x).map_err(|e| match e {
                    ScenarioError::BadValue { at, key, message } => ScenarioError::BadValue {
                        at,
                        key,
                        message: format!(
                            "run {k} of the study draws {x}: {message}; narrow the distribution so that every draw \
                             is within the range"
                        ),
                    },
                    e => e,
                })?;
                values.push(x);
            }
            draws.push(values);
        }
        Ok((study, draws))
    }

    /// The scenario of one run of the study: this one with the drawn `values` (in the
    /// order of `study.vary`) as start values, and without its `[study]` table.
    pub fn study_run(&self, study: &Study, values: &[ScalarValue]) -> Scenario {
        let mut s = self.clone();
        s.study = None;
        for (v, x) in study.vary.iter().zip(values) {
            s.parameters.entry(v.key.instance.clone()).or_default().insert(v.key.variable.clone(), x.clone());
        }
        s
    }
}
