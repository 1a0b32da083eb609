//! Small helpers shared by the panels.

/// Whether a control was let go this frame: a drag ended, or a change not made by dragging
/// (a click, the keyboard, typing): the moment a setting regenerates.
pub fn released(r: &egui::Response) -> bool {
    r.drag_stopped() || (r.changed() && !r.dragged())
}
