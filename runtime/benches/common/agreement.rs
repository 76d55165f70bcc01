//! Greedy-action agreement of a reduced-precision export with the f32 one on real frames
//! (`real_frames`), teacher-forced: both models see the same frames, goal and previous action
//! (the reference's own greedy action), each keeps its own recurrent memory, and every tick's
//! argmax actions and log-probabilities are compared.
use super::real_frames::Clip;
use export::vpt;
use runtime::policy::EdgeModel;

#[derive(Default)]
pub struct Agreement {
    pub steps: usize,
    pub buttons: usize,
    pub camera: usize,
    pub both: usize,
    /// Over every button and camera class of every step: |logp_test − logp_ref|.
    pub max_abs: f32,
    sum_abs: f64,
    count: usize,
    /// Per step, the reference's gap between its best and second-best class (buttons, camera).
    margins: Vec<f32>,
    /// Steps whose reference margin (either head) is below the largest error seen on that step.
    pub fragile: usize,
}

impl Agreement {
    pub fn mean_abs(&self) -> f64 {
        self.sum_abs / self.count.max(1) as f64
    }

    /// The comparison as the `key=value` fields the bench and the example print.
    pub fn fields(&self) -> String {
        let n = self.steps;
        format!(
            "steps={n} buttons={}/{n} camera={}/{n} both={}/{n} both_pct={:.1} logp_max_abs={:.4} logp_mean_abs={:.5} ref_median_margin={:.3} fragile_steps={}",
            self.buttons,
            self.camera,
            self.both,
            100.0 * self.both as f64 / n.max(1) as f64,
            self.max_abs,
            self.mean_abs(),
            self.median_margin(),
            self.fragile
        )
    }

    pub fn median_margin(&self) -> f32 {
        let mut m = self.margins.clone();
        m.sort_by(f32::total_cmp);
        m.get(m.len() / 2).copied().unwrap_or(f32::NAN)
    }

    fn add_logps(&mut self, reference: &[f32], test: &[f32]) -> f32 {
        let mut worst = 0f32;
        for (r, t) in reference.iter().zip(test) {
            let d = (r - t).abs();
            worst = worst.max(d);
            self.sum_abs += f64::from(d);
            self.count += 1;
        }
        self.max_abs = self.max_abs.max(worst);
        worst
    }
}

/// Gap between the largest and second-largest entry.
fn margin(logp: &[f32]) -> f32 {
    let (mut a, mut b) = (f32::NEG_INFINITY, f32::NEG_INFINITY);
    for &v in logp {
        if v > a {
            b = a;
            a = v;
        } else if v > b {
            b = v;
        }
    }
    a - b
}

/// Runs every clip through `reference` and `test` and accumulates the comparison.
pub fn compare(reference: &EdgeModel, test: &EdgeModel, clips: &[Clip]) -> Agreement {
    let mut agg = Agreement::default();
    for clip in clips {
        let mut sr = reference.new_state().unwrap();
        let mut st = test.new_state().unwrap();
        reference
            .begin_episode(&mut sr, &clip.goal, &clip.mask, clip.obj_id)
            .unwrap();
        test.begin_episode(&mut st, &clip.goal, &clip.mask, clip.obj_id)
            .unwrap();
        for f in &clip.frames {
            reference.vision(&mut sr, f).unwrap();
            test.vision(&mut st, f).unwrap();
            let r = reference.step(&mut sr).unwrap();
            let (rb, rc) = (r.buttons_logp.to_vec(), r.camera_logp.to_vec());
            let t = test.step(&mut st).unwrap();
            let (tb, tc) = (t.buttons_logp.to_vec(), t.camera_logp.to_vec());
            let ar = vpt::greedy(&rb, &rc);
            let at = vpt::greedy(&tb, &tc);
            agg.steps += 1;
            agg.buttons += usize::from(ar.buttons == at.buttons);
            agg.camera += usize::from(ar.camera == at.camera);
            agg.both += usize::from(ar.buttons == at.buttons && ar.camera == at.camera);
            let worst = agg.add_logps(&rb, &tb).max(agg.add_logps(&rc, &tc));
            let m = margin(&rb).min(margin(&rc));
            agg.margins.push(m);
            agg.fragile += usize::from(m < worst);
            let env = vpt::agent_to_env(&ar);
            sr.set_prev_action(&env.binary_values(), env.camera);
            st.set_prev_action(&env.binary_values(), env.camera);
        }
    }
    agg
}
