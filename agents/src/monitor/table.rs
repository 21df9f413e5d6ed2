//! The terminal view: a table of every vehicle, redrawn on each tick (ratatui).
//!
//! Only used when stdout is a terminal and `--json` is not given. The terminal is put in
//! raw mode on the alternate screen, so `q` and Ctrl-C arrive as keys (Ctrl-C exits 130,
//! as a Ctrl-C does everywhere in `platoon`). [`TableView`] owns a guard that restores
//! the terminal when it is dropped, so every way out of the monitor (quit, end of run,
//! an error returned with `?`, even a panic unwinding) leaves a usable terminal behind.

use std::io;
use std::time::Duration;

use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
use ratatui::crossterm::{cursor, execute, terminal};
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Row, Table};
use ratatui::{DefaultTerminal, Frame};

use super::snapshot::{Snapshot, VehicleRow};
use super::{MonitorError, View};

/// The column titles, with units.
const COLUMNS: [&str; 11] = [
    "vehicle",
    "gap [m]",
    "v [m/s]",
    "a [m/s^2]",
    "u [m/s^2]",
    "mode",
    "packet age [ticks]",
    "lost",
    "solve [us]",
    "watchdog",
    "shield",
];

fn cells(row: &VehicleRow) -> [String; 11] {
    let dash = || "-".to_string();
    [
        if row.id == 0 {
            "0 (leader)".to_string()
        } else {
            row.id.to_string()
        },
        row.gap.map_or_else(dash, |g| format!("{g:.2}")),
        format!("{:.2}", row.v),
        format!("{:.2}", row.a),
        format!("{:.2}", row.u),
        row.mode.to_string(),
        row.packet_age.map_or_else(dash, |a| a.to_string()),
        row.packets_lost.to_string(),
        format!("{:.0}", row.solve_time_us),
        if row.watchdog { "ACTIVE" } else { "" }.to_string(),
        match row.shield {
            Some(true) => "ACTED",
            Some(false) => "",
            None => "-",
        }
        .to_string(),
    ]
}

/// Draws the header line and the table of `latest` (or a waiting note) for run `run_id`.
pub(crate) fn draw(frame: &mut Frame, run_id: &str, latest: Option<&Snapshot>) {
    let [head, body] =
        Layout::vertical([Constraint::Length(1), Constraint::Min(0)]).areas(frame.area());
    let header = match latest {
        Some(snap) => format!(
            "platoon monitor  run {run_id}  tick {}  ({} vehicles)   q quits",
            snap.tick,
            snap.vehicles.len()
        ),
        None => format!("platoon monitor  run {run_id}  waiting for the next tick   q quits"),
    };
    frame.render_widget(
        Line::from(header).style(Style::new().add_modifier(Modifier::BOLD)),
        head,
    );
    let Some(snap) = latest else { return };
    let rows = snap.vehicles.iter().map(|v| {
        let style = if v.watchdog {
            Style::new().fg(Color::Red)
        } else if v.mode != 0 {
            Style::new().fg(Color::Yellow)
        } else {
            Style::new()
        };
        Row::new(cells(v)).style(style)
    });
    let widths = COLUMNS.map(|c| Constraint::Length(c.len().max(10) as u16));
    let table = Table::new(rows, widths)
        .header(Row::new(COLUMNS).style(Style::new().add_modifier(Modifier::UNDERLINED)))
        .column_spacing(1);
    frame.render_widget(table, body);
}

/// Restores the terminal when dropped: raw mode off, main screen back, cursor shown.
struct RestoreGuard;

impl Drop for RestoreGuard {
    fn drop(&mut self) {
        // Each step on its own: one failing must not leave the others undone.
        let _ = terminal::disable_raw_mode();
        let _ = execute!(io::stdout(), terminal::LeaveAlternateScreen, cursor::Show);
    }
}

/// The live table of one run in the terminal.
pub(crate) struct TableView {
    // The terminal before the guard: fields drop in order, and the guard restores last.
    terminal: DefaultTerminal,
    run_id: String,
    latest: Option<Snapshot>,
    dirty: bool,
    _restore: RestoreGuard,
}

impl TableView {
    /// Takes over the terminal for run `run_id` and draws the waiting screen.
    pub fn start(run_id: &str) -> Result<Self, MonitorError> {
        let restore = RestoreGuard;
        let terminal = ratatui::try_init()?;
        let mut view = Self {
            terminal,
            run_id: run_id.to_string(),
            latest: None,
            dirty: true,
            _restore: restore,
        };
        view.redraw()?;
        Ok(view)
    }

    /// The newest tick shown, if any.
    pub fn last_tick(&self) -> Option<u64> {
        self.latest.as_ref().map(|s| s.tick)
    }

    fn redraw(&mut self) -> Result<(), MonitorError> {
        let (run_id, latest) = (&self.run_id, self.latest.as_ref());
        self.terminal.draw(|frame| draw(frame, run_id, latest))?;
        self.dirty = false;
        Ok(())
    }
}

impl View for TableView {
    fn tick(&mut self, snap: &Snapshot) -> Result<(), MonitorError> {
        // Only the newest tick of a batch is drawn: drawing is the slow part.
        self.latest = Some(snap.clone());
        self.dirty = true;
        Ok(())
    }

    fn idle(&mut self) -> Result<Option<i32>, MonitorError> {
        while event::poll(Duration::ZERO)? {
            match event::read()? {
                Event::Key(key) if key.kind != KeyEventKind::Release => match key.code {
                    KeyCode::Char('c') if key.modifiers.contains(KeyModifiers::CONTROL) => {
                        return Ok(Some(130))
                    }
                    KeyCode::Char('q' | 'Q') | KeyCode::Esc => return Ok(Some(0)),
                    _ => {}
                },
                Event::Resize(..) => self.dirty = true,
                _ => {}
            }
        }
        if self.dirty {
            self.redraw()?;
        }
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::monitor::snapshot::tests::msg;
    use ratatui::backend::TestBackend;
    use ratatui::Terminal;

    fn screen(latest: Option<&Snapshot>) -> String {
        let mut terminal = Terminal::new(TestBackend::new(160, 8)).unwrap();
        terminal.draw(|f| draw(f, "c3-1a2b", latest)).unwrap();
        let buffer = terminal.backend().buffer();
        let width = buffer.area.width as usize;
        let symbols: Vec<&str> = buffer
            .content()
            .iter()
            .map(ratatui::buffer::Cell::symbol)
            .collect();
        symbols.chunks(width).map(|l| l.concat() + "\n").collect()
    }

    #[test]
    fn the_table_shows_header_columns_and_every_vehicle() {
        let mut snap = Snapshot::from_msg("c3-1a2b", &msg(42, 3)).unwrap();
        snap.vehicles[2].watchdog = true;
        let text = screen(Some(&snap));
        let lines: Vec<&str> = text.lines().collect();
        assert!(
            lines[0].contains("run c3-1a2b") && lines[0].contains("tick 42"),
            "{text}"
        );
        for column in COLUMNS {
            assert!(lines[1].contains(column), "no {column} in {text}");
        }
        assert!(
            lines[2].contains("0 (leader)") && lines[2].contains(" - "),
            "{text}"
        );
        assert!(
            lines[3].contains("11.00") && lines[3].contains("21.00"),
            "{text}"
        );
        assert!(lines[4].contains("ACTIVE"), "{text}");
    }

    #[test]
    fn before_the_first_tick_the_header_says_so() {
        let text = screen(None);
        assert!(text
            .lines()
            .next()
            .unwrap()
            .contains("waiting for the next tick"));
    }
}
