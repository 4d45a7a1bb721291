//! A stand-in network for the samplers' tests: it records what each call hands it and predicts what
//! the test says.

use std::sync::Mutex;

/// Keeps `record(inputs)` of every call and fills the call's x̂0 with `answer(inputs, out)`.
pub(crate) struct Recorder<T> {
    config: model::ModelConfig,
    calls: Mutex<Vec<T>>,
    record: fn(&model::Inputs<'_>) -> T,
    answer: fn(&model::Inputs<'_>, &mut [f32]),
}

impl<T> Recorder<T> {
    pub fn new(
        config: model::ModelConfig,
        record: fn(&model::Inputs<'_>) -> T,
        answer: fn(&model::Inputs<'_>, &mut [f32]),
    ) -> Self {
        Self { config, calls: Mutex::new(vec![]), record, answer }
    }

    /// What the calls recorded, in order.
    pub fn into_calls(self) -> Vec<T> {
        self.calls.into_inner().unwrap()
    }
}

impl<T: Send> model::Predictor for Recorder<T> {
    fn config(&self) -> &model::ModelConfig {
        &self.config
    }

    fn predict(
        &self,
        inp: &model::Inputs<'_>,
        _: &[bool],
        _: &mut model::Workspace,
        out: &mut [f32],
    ) -> model::Result<()> {
        self.calls.lock().unwrap().push((self.record)(inp));
        (self.answer)(inp, out);
        Ok(())
    }
}
