//! Operator commands, applied by [`Mission::command`]: every one is answered by exactly one
//! [`Event::Ack`] (accepted or not, with the reason) and journaled as a [`Decision::Command`].
//!
//! Owns the rules of each [`Action`]:
//! - `Approve` / `Reject`: the registry's transitions; a rejected scaffold is never visited (the
//!   planner skips it, a scan of it is abandoned).
//! - `Replan`, `SetGoal` (in the ROI; goes first, held until reached or cleared), `ClearGoal`.
//! - `Teleop`: autonomy yields (state `Teleop`), the twist is sent at once; the dead-man in
//!   [`Mission::tick`] stops the robot when no twist came for `deadman_s`.
//! - `Pause` stops and holds; `Resume` goes back to autonomy from `Paused` or `Teleop`.
//! - `EmergencyStop`: `Stop` at once and state `Stopped`, which nothing leaves: `Resume` is
//!   refused unless [`super::MissionConfig::allow_resume_after_emergency_stop`]; `Teleop`,
//!   `Pause` and `Replan` are refused while stopped.

use nalgebra::Point2;

use super::{Action, Decision, Event, Mission, MissionState, OperatorCommand, TeleopState, Tick};
use crate::types::{RobotCommand, Time};

impl Mission {
    /// Applies one operator command at `now`; the events start with its [`Event::Ack`] and may
    /// hold a robot command to send at once ([`Event::RobotCommandIssued`]).
    pub fn command(&mut self, cmd: OperatorCommand, now: Time) -> Vec<Event> {
        self.now = self.now.max(now);
        let mut out = Tick::default();
        let (accepted, reason) = match self.apply(&cmd.action, now, &mut out) {
            Ok(r) => (true, r),
            Err(r) => (false, r),
        };
        let mut events = vec![Event::Ack {
            id: cmd.id.clone(),
            accepted,
            reason: reason.clone(),
        }];
        self.decide(
            &mut events,
            Decision::Command {
                id: cmd.id,
                action: cmd.action,
                accepted,
                reason,
            },
        );
        events.extend(out.events);
        events
    }

    fn apply(&mut self, action: &Action, now: Time, out: &mut Tick) -> Result<String, String> {
        let stopped = self.state == MissionState::Stopped;
        let refuse_stopped = || Err("refused: emergency stop is active".to_string());
        match action {
            Action::Approve { scaffold } => self.set_status(*scaffold, true, out),
            Action::Reject { scaffold } => self.set_status(*scaffold, false, out),
            Action::Replan => {
                if stopped {
                    return refuse_stopped();
                }
                self.replan = Some("operator asked to replan".into());
                Ok("replanning".into())
            }
            Action::SetGoal { x_m, y_m, yaw_rad } => {
                if ![x_m, y_m, yaw_rad].iter().all(|v| v.is_finite()) {
                    return Err("goal is not a finite pose".into());
                }
                if !self.config.roi.contains(*x_m, *y_m) {
                    return Err(format!("goal ({x_m:.2}, {y_m:.2}) m is outside the ROI"));
                }
                self.goal = Some((Point2::new(*x_m, *y_m), *yaw_rad));
                self.replan = Some("operator goal".into());
                Ok("goal set: it goes first".into())
            }
            Action::ClearGoal => match self.goal.take() {
                Some(_) => {
                    self.replan = Some("operator cleared the goal".into());
                    Ok("goal cleared".into())
                }
                None => Err("no goal is set".into()),
            },
            Action::Teleop { twist } => {
                if stopped {
                    return refuse_stopped();
                }
                let finite = twist
                    .linear_mps
                    .iter()
                    .chain(twist.angular_radps.iter())
                    .all(|v| v.is_finite());
                if !finite {
                    return Err("twist is not finite".into());
                }
                self.teleop = Some(TeleopState {
                    last_twist_at: now,
                    stopped: false,
                });
                self.route = None;
                self.scan_started = None;
                self.issue(RobotCommand::Velocity(*twist), out);
                self.set_state(MissionState::Teleop, "operator drives", &mut out.events);
                Ok("twist forwarded".into())
            }
            Action::Pause => {
                if stopped {
                    return refuse_stopped();
                }
                if self.state == MissionState::Paused {
                    return Err("already paused".into());
                }
                self.hold(MissionState::Paused, "operator paused", out);
                Ok("paused".into())
            }
            Action::Resume => {
                let allowed = match self.state {
                    MissionState::Paused | MissionState::Teleop => true,
                    MissionState::Stopped => self.config.allow_resume_after_emergency_stop,
                    _ => return Err("nothing to resume: not paused, in teleop or stopped".into()),
                };
                if !allowed {
                    return Err("refused: resume after an emergency stop is not allowed \
                                (allow_resume_after_emergency_stop); start a new mission"
                        .into());
                }
                if self.state == MissionState::Teleop {
                    self.issue(RobotCommand::Stop, out);
                }
                self.teleop = None;
                self.replan = Some("operator resumed".into());
                self.set_state(MissionState::Idle, "operator resumed", &mut out.events);
                Ok("resumed".into())
            }
            Action::EmergencyStop => {
                self.hold(MissionState::Stopped, "emergency stop", out);
                Ok("stopped".into())
            }
        }
    }

    /// Stops the robot and enters a held state, dropping the route and any scan in progress.
    fn hold(&mut self, state: MissionState, reason: &str, out: &mut Tick) {
        self.route = None;
        self.scan_started = None;
        self.teleop = None;
        self.issue(RobotCommand::Stop, out);
        self.set_state(state, reason, &mut out.events);
    }

    fn set_status(&mut self, id: u32, approve: bool, out: &mut Tick) -> Result<String, String> {
        let result = if approve {
            self.registry.approve(id)
        } else {
            self.registry.reject(id)
        };
        let change = result.map_err(|e| e.to_string())?;
        if change.from != change.to {
            out.events.push(Event::ScaffoldStatus(change));
            self.decide(
                &mut out.events,
                Decision::ScaffoldStatus {
                    scaffold: id,
                    from: Some(change.from),
                    to: change.to,
                },
            );
            self.replan = Some(format!("scaffold {id} is {:?}", change.to));
        }
        Ok(format!("scaffold {id} is {:?}", change.to))
    }
}
