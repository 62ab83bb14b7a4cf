//! Key bindings and the help overlay. One table per mode drives both the key handling and the
//! overlay, so the help can never list a key that does something else.

use egui::{Key, Modifiers};

/// Everything a key can do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    Next,
    Prev,
    NextUnannotated,
    Unreliable,
    Skip,
    Clear,
    Undo,
    Redo,
    ToggleMarkMode,
    ToggleSide,
    CancelDraft,
    ZoomReset,
    ZoomIn,
    ZoomOut,
    Help,
    /// Accept the proposal unchanged and go to the next image without a decision.
    Accept,
    /// Show / hide the review grid.
    ReviewGrid,
    /// The review grid's next sort order.
    GridSort,
    Left,
    Right,
    Unsure,
}

pub struct Binding {
    pub action: Action,
    /// Checked in table order; more specific chords come first (Ctrl+Shift+Z before Ctrl+Z).
    pub keys: &'static [(Modifiers, Key)],
    pub label: &'static str,
    pub text: &'static str,
}

const CTRL_SHIFT: Modifiers = Modifiers::COMMAND.plus(Modifiers::SHIFT);
const NONE: Modifiers = Modifiers::NONE;

pub const ANNOTATE_KEYS: &[Binding] = &[
    Binding {
        action: Action::Redo,
        keys: &[(CTRL_SHIFT, Key::Z), (Modifiers::COMMAND, Key::Y), (NONE, Key::Y)],
        label: "Y / Ctrl+Y / Ctrl+Shift+Z",
        text: "redo (per image, unlimited)",
    },
    Binding {
        action: Action::Undo,
        keys: &[(Modifiers::COMMAND, Key::Z), (NONE, Key::Z)],
        label: "Z / Ctrl+Z",
        text: "undo: the last click, then saved changes (per image, unlimited)",
    },
    Binding {
        action: Action::Next,
        keys: &[(NONE, Key::ArrowRight), (NONE, Key::D), (NONE, Key::PageDown)],
        label: "Right / D / PgDn",
        text: "next image",
    },
    Binding {
        action: Action::Prev,
        keys: &[(NONE, Key::ArrowLeft), (NONE, Key::A), (NONE, Key::PageUp)],
        label: "Left / A / PgUp",
        text: "previous image",
    },
    Binding {
        action: Action::Accept,
        keys: &[(NONE, Key::Enter)],
        label: "Enter",
        text: "accept the dashed proposal as it is and go to the next image without a decision",
    },
    Binding {
        action: Action::ReviewGrid,
        keys: &[(NONE, Key::G)],
        label: "G",
        text: "review grid: every image with its marks and ω, sortable by disagreement",
    },
    Binding {
        action: Action::GridSort,
        keys: &[(NONE, Key::O)],
        label: "O",
        text: "review grid: next sort order (folder, between annotators, with the proposal)",
    },
    Binding {
        action: Action::NextUnannotated,
        keys: &[(NONE, Key::N)],
        label: "N",
        text: "jump to the next image without a decision",
    },
    Binding {
        action: Action::Unreliable,
        keys: &[(NONE, Key::U)],
        label: "U",
        text: "mark unreliable (VP outside the frame…) and go on",
    },
    Binding { action: Action::Skip, keys: &[(NONE, Key::S)], label: "S", text: "skip for now and go on" },
    Binding {
        action: Action::Clear,
        keys: &[(NONE, Key::Delete), (NONE, Key::Backspace)],
        label: "Del / Backspace",
        text: "clear the image's marks (saved; undoable), or put a proposal aside to click your own",
    },
    Binding {
        action: Action::ToggleMarkMode,
        keys: &[(NONE, Key::M)],
        label: "M",
        text: "switch marking: VP + median point <-> floor–wall edges",
    },
    Binding {
        action: Action::ToggleSide,
        keys: &[(NONE, Key::Tab)],
        label: "Tab",
        text: "edges: switch between the left and the right edge",
    },
    Binding {
        action: Action::CancelDraft,
        keys: &[(NONE, Key::Escape)],
        label: "Esc",
        text: "drop unsaved clicks / close help",
    },
    Binding {
        action: Action::ZoomReset,
        keys: &[(NONE, Key::Num0), (NONE, Key::Home)],
        label: "0 / Home",
        text: "zoom reset (fit the image)",
    },
    Binding {
        action: Action::ZoomIn,
        keys: &[(NONE, Key::Plus), (NONE, Key::Equals)],
        label: "+",
        text: "zoom in at the cursor (wheel also; up to 64×)",
    },
    Binding { action: Action::ZoomOut, keys: &[(NONE, Key::Minus)], label: "-", text: "zoom out at the cursor" },
    Binding {
        action: Action::Help,
        keys: &[(NONE, Key::F1), (NONE, Key::H), (NONE, Key::Questionmark)],
        label: "F1 / H / ?",
        text: "show / hide this help",
    },
];

/// Mouse actions, listed in the overlay under the keys.
pub const ANNOTATE_MOUSE: &[(&str, &str)] = &[
    ("click", "place the VP, then a median-line point below it (or an edge end); replaces a proposal"),
    ("drag a handle", "move a point (also a proposal's); saved when released"),
    ("drag empty canvas / right / middle drag", "pan"),
    ("wheel", "zoom around the cursor"),
];

pub const JUDGE_KEYS: &[Binding] = &[
    Binding {
        action: Action::Left,
        keys: &[(NONE, Key::ArrowLeft)],
        label: "Left arrow",
        text: "LEFT: the robot should turn left",
    },
    Binding {
        action: Action::Right,
        keys: &[(NONE, Key::ArrowRight)],
        label: "Right arrow",
        text: "RIGHT: the robot should turn right",
    },
    Binding {
        action: Action::Unsure,
        keys: &[(NONE, Key::ArrowDown), (NONE, Key::ArrowUp), (NONE, Key::Space)],
        label: "Down / Up / Space",
        text: "unsure",
    },
    Binding {
        action: Action::Help,
        keys: &[(NONE, Key::F1), (NONE, Key::H), (NONE, Key::Questionmark)],
        label: "F1 / H / ?",
        text: "show / hide this help",
    },
];

/// The actions whose keys were pressed this frame (keys are consumed, in table order).
pub fn pressed(ui: &egui::Ui, table: &[Binding]) -> Vec<Action> {
    let mut out = Vec::new();
    ui.input_mut(|i| {
        for b in table {
            for &(m, k) in b.keys {
                let n = i.count_and_consume_key(m, k);
                out.extend(std::iter::repeat_n(b.action, n));
            }
        }
    });
    out
}

/// The overlay listing every key of `table` (and `mouse` lines); `saved_to` names the file
/// each confirmed change goes to (the journal, or judge mode's judgments.csv).
pub fn overlay(
    ctx: &egui::Context,
    title: &str,
    table: &[Binding],
    mouse: &[(&str, &str)],
    saved_to: &str,
    open: &mut bool,
) {
    let mut still_open = *open;
    egui::Window::new(title)
        .open(&mut still_open)
        .collapsible(false)
        .resizable(false)
        .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
        .show(ctx, |ui| {
            egui::Grid::new("help-grid").striped(true).num_columns(2).show(ui, |ui| {
                for b in table {
                    ui.monospace(b.label);
                    ui.label(b.text);
                    ui.end_row();
                }
                for (what, text) in mouse {
                    ui.monospace(*what);
                    ui.label(*text);
                    ui.end_row();
                }
            });
            ui.separator();
            ui.label(format!("Every confirmed change is appended to {saved_to} and fsync'd before it shows as saved."));
        });
    *open = still_open;
}
