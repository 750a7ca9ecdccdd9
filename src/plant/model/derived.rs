//! What the integration derives from the parameters alone, kept beside the state but not
//! part of it ([`Derived`]): the coefficients, the network matrix, the step bounds and the
//! exponential integrator's coefficients of the last internal step lengths; and the count of
//! internal steps a communication step takes ([`steps_of`]).
//!
//! Owns: [`Derived`], its cache, and [`PlantParams::internal_steps`]. Must not touch: the
//! state, the equations, the integration itself, FMI.

use super::*;

/// [`Plant::internal_steps`] with the step bounds `bound` (averaged) and `switched` of
/// `params`.
pub(super) fn steps_of(params: &PlantParams, bound: f64, switched: f64, h: f64) -> u64 {
    match params.inverter_model {
        InverterModel::Averaged => substeps(h, bound),
        InverterModel::Switched => {
            let boundaries = (SEGMENTS as u64).saturating_mul(substeps(h, params.t_sw) + 1);
            // the 6-pulse rectifier's kinks, 6 per grid period
            let kinks = match params.rectifier_model {
                RectifierModel::Constant => 0,
                RectifierModel::SixPulse => substeps(h * (6.0 * params.f_grid), 1.0) + 1,
            };
            substeps(h, switched).saturating_add(boundaries).saturating_add(kinks)
        }
    }
}

impl PlantParams {
    /// [`Plant::internal_steps`] of a plant with these parameters (for a parameter set not
    /// yet applied, such as a new `R_c`).
    pub fn internal_steps(&self, h: f64) -> u64 {
        steps_of(self, self.internal_step_bound(), self.switched_step_bound(), h)
    }
}

/// What the integration derives from the parameters alone — the coefficients, the network
/// matrix, the event piece length and the exponential-integrator coefficients of the last
/// internal step lengths used — so it is not part of the plant's state (not serialized,
/// ignored by `==`, rebuilt on first use).
#[derive(Clone, Debug, Default)]
pub(super) struct Derived(pub(super) Option<Box<DerivedData>>);

#[derive(Clone, Debug)]
pub(super) struct DerivedData {
    pub(super) c: Coeffs,
    pub(super) a: Block,
    pub(super) event_step: f64,
    /// [`PlantParams::internal_step_bound`].
    pub(super) step_bound: f64,
    /// [`PlantParams::switched_step_bound`].
    pub(super) switched_step: f64,
    etd: [Option<(u64, EtdCoeffs)>; 2],
    next: usize,
    /// The switched CSI's kernel terms of each switching vector.
    pub(super) vectors: [VectorCoeffs; VECTORS],
}

impl PartialEq for Derived {
    fn eq(&self, _: &Derived) -> bool {
        true // derived from the parameters, not state
    }
}

impl Derived {
    /// The derived data (computed on first use).
    pub(super) fn data(&mut self, params: &PlantParams) -> &mut DerivedData {
        self.0.get_or_insert_with(|| {
            let c = Coeffs::new(params);
            Box::new(DerivedData {
                vectors: VectorCoeffs::all(&c),
                c,
                a: network_matrix(params),
                event_step: params.event_step(),
                step_bound: params.internal_step_bound(),
                switched_step: params.switched_step_bound(),
                etd: [None, None],
                next: 0,
            })
        })
    }

    /// The derived data, with the ETD coefficients for internal steps of length `dt`
    /// (computed on a miss) as the second element.
    pub(super) fn get(&mut self, params: &PlantParams, dt: f64) -> (&DerivedData, usize) {
        self.data(params);
        let Some(data) = self.0.as_deref_mut() else { unreachable!("Derived::data fills it") };
        let key = dt.to_bits();
        let slot = match data.etd.iter().position(|e| e.is_some_and(|(k, _)| k == key)) {
            Some(slot) => slot,
            None => {
                let e = EtdCoeffs::new(&data.a, network_size(params.cable_model), dt);
                let slot = data.next;
                data.etd[slot] = Some((key, e));
                data.next = (slot + 1) % data.etd.len();
                slot
            }
        };
        (data, slot)
    }
}

impl DerivedData {
    pub(super) fn etd(&self, slot: usize) -> &EtdCoeffs {
        match &self.etd[slot] {
            Some((_, e)) => e,
            None => unreachable!("Derived::get fills the slot it returns"),
        }
    }
}
