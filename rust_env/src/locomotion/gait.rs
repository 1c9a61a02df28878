//! The scripted gait's movement loops (Section III, Figs. 3-4), on top of
//! [`crate::locomotion::stance`].
//!
//! A front-leg movement loop moves the front right leg, then the front left, forward by one
//! stride; a rear-leg loop the rear left, then the rear right. Before the front legs move the
//! body shifts backward, before the rear legs it shifts forward, so that the centre of mass
//! keeps a stability margin over the three legs that stay down; a lift whose margin would be
//! below the configured minimum is refused with an error, not executed. Parameters live in
//! `configs/gait/climb.yaml` ([`crate::locomotion::params`]). The climbing phases (onto a step
//! and up it) are in [`crate::locomotion::climb`]; these loops walk on flat ground.

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::locomotion::params::GaitParams;
use crate::locomotion::stance::{margin_without_leg, MoveRunner};

/// Runs movement loops with a [`MoveRunner`].
pub struct Gait {
    /// The parameters.
    pub params: GaitParams,
}

impl Gait {
    /// Swing one leg forward by a stride: lift, move forward, put down.
    fn swing(&self, r: &mut MoveRunner, leg: usize) -> Result<()> {
        let margin = margin_without_leg(r.sim.state(), leg);
        if margin < self.params.min_stability_margin_m {
            return Err(Error::gait(
                "gait",
                format!(
                    "refusing to lift leg {leg}: the other legs' stability margin would be \
                     {margin:.4} m, below the minimum {:.4} m",
                    self.params.min_stability_margin_m
                ),
            ));
        }
        let p = &self.params;
        let up = Vector3::new(0.0, 0.0, p.clearance_m);
        let s = r.stance().leg_moved(leg, up);
        r.move_to(&s, p.settle_s)?;
        let s = r
            .stance()
            .leg_moved(leg, Vector3::new(p.stride_m, 0.0, 0.0));
        r.move_to(&s, p.settle_s)?;
        let s = r.stance().leg_moved(leg, -up);
        r.move_to(&s, p.settle_s)?;
        Ok(())
    }

    fn shift_body(&self, r: &mut MoveRunner, dx: f64) -> Result<()> {
        let s = r.stance().body_moved(Vector3::new(dx, 0.0, 0.0));
        r.move_to(&s, self.params.settle_s)?;
        Ok(())
    }

    /// One walking cycle on level ground: body backward, front loop (right, left); body
    /// forward, rear loop (left, right); body back to the middle. The robot advances by one
    /// stride.
    pub fn walk_cycle(&self, r: &mut MoveRunner) -> Result<()> {
        let (shift, stride) = (self.params.body_shift_m, self.params.stride_m);
        self.shift_body(r, -shift)?;
        self.swing(r, 1)?;
        self.swing(r, 0)?;
        self.shift_body(r, 2.0 * shift + stride)?;
        self.swing(r, 2)?;
        self.swing(r, 3)?;
        self.shift_body(r, -shift)
    }
}
