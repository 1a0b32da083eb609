//! The side-by-side 3D view (human skeleton and NAO), drawn by the scene renderer into a
//! texture that egui shows; orbit (drag), pan (shift or secondary drag) and zoom (scroll) move
//! the camera of the view under the pointer.

use eframe::egui_wgpu;
use egui::{Sense, Vec2};

use super::state::State;
use crate::render::Renderer;

/// The renderer and the texture egui shows its frames in.
pub struct Viewport {
    /// The scene renderer (None: no 3D view, for machines without a GPU adapter).
    pub renderer: Option<Renderer>,
    /// The texture the renderer's frames are shown in, once registered with egui.
    texture: Option<egui::TextureId>,
}

impl Viewport {
    /// A viewport drawing with `renderer`.
    pub fn new(renderer: Option<Renderer>) -> Viewport {
        Viewport {
            renderer,
            texture: None,
        }
    }

    /// Draws the views of the state's current frame and moves its cameras.
    pub fn ui(
        &mut self,
        state: &mut State,
        ui: &mut egui::Ui,
        render_state: Option<&egui_wgpu::RenderState>,
    ) {
        let size = ui.available_size().max(Vec2::splat(16.0));
        let ppp = ui.ctx().pixels_per_point();
        let pixels = [(size.x * ppp).round() as u32, (size.y * ppp).round() as u32];
        let views = state.views();
        let (Some(renderer), Some(rs)) = (self.renderer.as_mut(), render_state) else {
            ui.centered_and_justified(|ui| ui.label("no 3D view: no graphics adapter"));
            return;
        };
        if views.is_empty() {
            ui.centered_and_justified(|ui| {
                ui.label("Open a BVH file (type its path above, or drop it on the window)")
            });
            return;
        }
        if let Err(e) = renderer.draw(&views, pixels[0], pixels[1]) {
            state.message = Some(e.to_string());
            return;
        }
        let Some(texture) = renderer.frame_texture() else {
            return;
        };
        let view = texture.create_view(&Default::default());
        let mut egui_renderer = rs.renderer.write();
        let id = match self.texture {
            Some(id) => {
                egui_renderer.update_egui_texture_from_wgpu_texture(
                    &rs.device,
                    &view,
                    wgpu::FilterMode::Linear,
                    id,
                );
                id
            }
            None => {
                egui_renderer.register_native_texture(&rs.device, &view, wgpu::FilterMode::Linear)
            }
        };
        self.texture = Some(id);
        drop(egui_renderer);
        let response = ui.add(egui::Image::new((id, size)).sense(Sense::click_and_drag()));
        move_cameras(state, ui, &response, size);
    }
}

/// Orbit, pan and zoom of the camera of the view under the pointer.
fn move_cameras(state: &mut State, ui: &egui::Ui, response: &egui::Response, size: Vec2) {
    let Some(cameras) = state.cameras.as_mut() else {
        return;
    };
    let side = match response.hover_pos() {
        Some(p) if p.x > response.rect.center().x => 1,
        _ => 0,
    };
    if response.dragged() {
        let d = response.drag_delta();
        let pan =
            ui.input(|i| i.modifiers.shift) || response.dragged_by(egui::PointerButton::Secondary);
        let camera = &mut cameras[side];
        if pan {
            camera.pan(-d.x / size.y, d.y / size.y);
        } else {
            camera.orbit(-d.x * 0.01, d.y * 0.01);
        }
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            cameras[side].zoom((-scroll * 0.002).exp());
        }
    }
}
