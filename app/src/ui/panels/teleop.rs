//! The teleop panel: drive the robot by hand with WASD / arrows or the on-screen pad while the
//! dead-man (Space, or the on-screen button) is held; a speed limit.
//!
//! Owns the key and pad state and the rate at which twists go out. While the dead-man is held
//! a twist goes out every [`SEND_PERIOD_S`] (the mission's own dead-man stops the robot when
//! they stop coming); releasing it sends one zero twist, which stops the robot at once.

use eframe::egui::{self, Key, RichText, Vec2};
use sitescan_core::mission::Action;
use sitescan_core::types::Twist;

use super::Shared;
use crate::ui::view::MissionView;

/// Twists go out at 10 Hz while driving: well inside the mission's 0.5 s dead-man.
pub const SEND_PERIOD_S: f64 = 0.1;

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct TeleopPanel {
    /// Forward speed at full stick, m/s (a dog walks at about 1).
    pub speed_limit_mps: f64,
    /// Turn rate at full stick, rad/s.
    pub turn_limit_radps: f64,
    #[serde(skip)]
    pad: [f32; 2],
    #[serde(skip)]
    pad_deadman: bool,
    #[serde(skip)]
    driving: bool,
    #[serde(skip)]
    last_sent_at: Option<f64>,
    /// The last twist sent (for the panel and tests).
    #[serde(skip)]
    pub last_twist: Option<Twist>,
}

impl Default for TeleopPanel {
    fn default() -> Self {
        Self {
            speed_limit_mps: 0.8,
            turn_limit_radps: 0.8,
            pad: [0.0; 2],
            pad_deadman: false,
            driving: false,
            last_sent_at: None,
            last_twist: None,
        }
    }
}

/// Forward and turn (each -1..1) from the keys held.
fn keys_stick(input: &egui::InputState) -> [f32; 2] {
    let held = |a: Key, b: Key| input.key_down(a) || input.key_down(b);
    let forward = f32::from(u8::from(held(Key::W, Key::ArrowUp)))
        - f32::from(u8::from(held(Key::S, Key::ArrowDown)));
    let turn = f32::from(u8::from(held(Key::A, Key::ArrowLeft)))
        - f32::from(u8::from(held(Key::D, Key::ArrowRight)));
    [forward, turn]
}

impl TeleopPanel {
    /// Reads the keys (every frame, whether the panel is shown or not) and sends twists.
    pub fn drive(&mut self, ctx: &egui::Context, shared: &mut Shared) {
        let typing = ctx.egui_wants_keyboard_input();
        let (now, deadman_key, stick) = ctx.input(|i| {
            (
                i.time,
                !typing && i.key_down(Key::Space),
                if typing { [0.0; 2] } else { keys_stick(i) },
            )
        });
        let deadman = deadman_key || self.pad_deadman;
        let stick = if self.pad_deadman && stick == [0.0; 2] {
            self.pad
        } else {
            stick
        };
        if deadman {
            let due = self.last_sent_at.is_none_or(|t| now - t >= SEND_PERIOD_S);
            if due || !self.driving {
                let twist = Twist::planar(
                    f64::from(stick[0]) * self.speed_limit_mps,
                    0.0,
                    f64::from(stick[1]) * self.turn_limit_radps,
                );
                shared.outbox.push(Action::Teleop { twist });
                self.last_twist = Some(twist);
                self.last_sent_at = Some(now);
            }
            self.driving = true;
            ctx.request_repaint();
        } else if self.driving {
            // Dead-man released: stop now, do not wait for the robot's timeout.
            let twist = Twist::planar(0.0, 0.0, 0.0);
            shared.outbox.push(Action::Teleop { twist });
            self.last_twist = Some(twist);
            self.driving = false;
            self.last_sent_at = None;
        }
    }

    pub fn ui(&mut self, ui: &mut egui::Ui, view: &MissionView, shared: &mut Shared) {
        ui.label("Hold Space (dead-man) and drive with W A S D or the arrows.");
        ui.add(egui::Slider::new(&mut self.speed_limit_mps, 0.1..=1.5).text("speed limit m/s"));
        ui.add(egui::Slider::new(&mut self.turn_limit_radps, 0.1..=1.5).text("turn limit rad/s"));
        ui.horizontal(|ui| {
            let (rect, response) = ui.allocate_exact_size(Vec2::splat(120.0), egui::Sense::drag());
            let painter = ui.painter_at(rect);
            painter.rect_stroke(
                rect,
                8.0,
                ui.visuals().widgets.inactive.bg_stroke,
                egui::StrokeKind::Inside,
            );
            painter.circle_stroke(rect.center(), 50.0, ui.visuals().widgets.inactive.fg_stroke);
            self.pad_deadman = response.is_pointer_button_down_on();
            if let (true, Some(pos)) = (self.pad_deadman, response.interact_pointer_pos()) {
                let d = (pos - rect.center()) / 50.0;
                self.pad = [(-d.y).clamp(-1.0, 1.0), (-d.x).clamp(-1.0, 1.0)];
            } else {
                self.pad = [0.0; 2];
            }
            let knob = rect.center() + Vec2::new(-self.pad[1], -self.pad[0]) * 50.0;
            painter.circle_filled(knob, 12.0, ui.visuals().selection.bg_fill);
            ui.vertical(|ui| {
                ui.label("press and drag the pad:");
                ui.label("the press is the dead-man");
                if self.driving {
                    ui.label(
                        RichText::new("DRIVING")
                            .strong()
                            .color(egui::Color32::from_rgb(255, 170, 0)),
                    );
                } else {
                    ui.weak("not driving");
                }
                if let Some(t) = self.last_twist {
                    ui.monospace(format!(
                        "fwd {:+.2} m/s\nturn {:+.2} rad/s",
                        t.linear_mps.x, t.angular_radps.z
                    ));
                }
            });
        });
        if view.state == sitescan_core::mission::MissionState::Teleop {
            ui.label("The robot is under teleop: autonomy waits.");
            if ui.button("hand back to autonomy (resume)").clicked() {
                shared.outbox.push(Action::Resume);
            }
        }
    }
}
