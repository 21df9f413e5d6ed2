//! The terminal view (ratatui): a header of what the platoon is doing, a sparkline of its
//! smallest gap, and a row per vehicle, redrawn on each tick.
//!
//! Only used when stdout is a terminal and `--json` is not given. The layout fits 80x24
//! and uses what a bigger terminal gives: wider columns, more rows (a platoon taller than
//! the screen scrolls with the arrows and PgUp / PgDn). The terminal is put in raw mode
//! on the alternate screen, so `q` and Ctrl-C arrive as keys (Ctrl-C exits 130, as it does
//! everywhere in `platoon`). [`TableView`] owns a guard that restores the terminal when
//! it is dropped, so every way out of the monitor (quit, end of run, an error returned
//! with `?`, even a panic unwinding) leaves a usable terminal behind; when the run ends
//! the last frame is printed again on the main screen ([`TableView::final_frame`]), so it
//! survives the monitor.

use std::io;
use std::time::{Duration, Instant};

use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
use ratatui::crossterm::{cursor, execute, terminal};
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Row, Sparkline, Table};
use ratatui::{DefaultTerminal, Frame, Terminal};

use super::snapshot::{Snapshot, VehicleRow};
use super::text::Tally;
use super::{MonitorError, View};

/// The column titles (units in the header line above them).
const COLUMNS: [&str; 10] = [
    "veh", "gap", "v", "a", "u", "mode", "shield", "age", "lost", "solve",
];
/// The narrowest width of each column; spare room is shared out.
const WIDTHS: [u16; 10] = [6, 7, 6, 6, 6, 6, 6, 4, 5, 6];
/// Lines above the table: two of header, three of sparkline, a units line.
const HEAD_LINES: u16 = 6;
/// Gap samples the sparkline keeps.
const HISTORY: usize = 400;

fn cells(row: &VehicleRow) -> [String; 10] {
    let dash = || "-".to_string();
    [
        if row.id == 0 {
            "0 lead".to_string()
        } else {
            row.id.to_string()
        },
        row.gap.map_or_else(dash, |g| format!("{g:.2}")),
        format!("{:.2}", row.v),
        format!("{:.2}", row.a),
        format!("{:.2}", row.u),
        match (row.watchdog, row.mode) {
            (true, _) => "WDOG",
            (false, 0) => "",
            (false, _) => "EMER",
        }
        .to_string(),
        match row.shield {
            Some(true) => "ACTED",
            Some(false) => "",
            None => "-",
        }
        .to_string(),
        row.packet_age.map_or_else(dash, |a| a.to_string()),
        row.packets_lost.to_string(),
        format!("{:.0}", row.solve_time_us),
    ]
}

/// What the header says beyond the newest tick: counted over every tick seen.
#[derive(Debug, Default)]
pub(crate) struct Watched {
    tally: Tally,
    /// The smallest follower gap so far: (gap, follower, tick).
    smallest: Option<(f64, u32, u64)>,
    /// The platoon's smallest gap per tick seen, newest last (cm, at least 0).
    history: Vec<u64>,
    /// The first tick seen and when (for the real-time factor).
    first: Option<(f64, Instant)>,
}

impl Watched {
    fn observe(&mut self, snap: &Snapshot) {
        self.tally.observe(snap);
        if let Some((gap, id)) = snap.smallest_gap() {
            if self.smallest.is_none_or(|(g, _, _)| gap < g) {
                self.smallest = Some((gap, id, snap.tick));
            }
            self.history.push((gap.max(0.0) * 100.0).min(1e9) as u64);
            if self.history.len() > HISTORY {
                self.history.remove(0);
            }
        }
        self.first.get_or_insert((snap.time_s, Instant::now()));
    }

    /// Simulated seconds per wall second since the first tick seen.
    fn real_time_factor(&self, snap: &Snapshot) -> Option<f64> {
        let (t0, at) = self.first?;
        let wall = at.elapsed().as_secs_f64();
        (wall > 0.5).then(|| (snap.time_s - t0) / wall)
    }
}

/// How a header of `width` columns names run `run_id` when the rest of its line takes
/// `rest` columns: by its id, or by its name (the id without its ULID) when the id does
/// not fit.
fn run_label(run_id: &str, rest: usize, width: usize) -> &str {
    if "run ".len() + run_id.len() + rest <= width {
        run_id
    } else {
        platoon_wire::names::run_name(run_id)
    }
}

/// The two header lines, for a terminal `width` columns wide.
fn header(run_id: &str, snap: &Snapshot, watched: &Watched, width: usize) -> [String; 2] {
    let rtf = watched
        .real_time_factor(snap)
        .map_or("-".to_string(), |f| format!("{f:.1}x"));
    let rest = format!(
        "  t {:.1} s  tick {}  {rtf}  q quits",
        snap.time_s, snap.tick
    );
    let first = format!("run {}{rest}", run_label(run_id, rest.len(), width));
    let smallest = watched.smallest.map_or("-".to_string(), |(g, id, tick)| {
        format!("{g:.2} m (f{id}, tick {tick})")
    });
    let [scheduled, delivered] = snap.packets;
    let ratio = if scheduled > 0 {
        format!("{:.1} %", 100.0 * delivered as f64 / scheduled as f64)
    } else {
        "-".to_string()
    };
    let second = format!(
        "collisions {}  smallest gap {smallest}  delivered {ratio}",
        watched.tally.collisions
    );
    [first, second]
}

/// Draws the frame of `latest` (or a waiting note) for run `run_id`, the table from row
/// `scroll` on.
pub(crate) fn draw(
    frame: &mut Frame,
    run_id: &str,
    latest: Option<&Snapshot>,
    watched: &Watched,
    scroll: usize,
) {
    let [head, spark, units, body] = Layout::vertical([
        Constraint::Length(2),
        Constraint::Length(3),
        Constraint::Length(1),
        Constraint::Min(0),
    ])
    .areas(frame.area());
    let bold = Style::new().add_modifier(Modifier::BOLD);
    let Some(snap) = latest else {
        let rest = ": waiting for the next tick  q quits";
        let label = run_label(run_id, rest.len(), usize::from(head.width));
        let note = format!("run {label}{rest}");
        frame.render_widget(Line::from(note).style(bold), head);
        return;
    };
    let [first, second] = header(run_id, snap, watched, usize::from(head.width));
    let [l1, l2] = Layout::vertical([Constraint::Length(1); 2]).areas(head);
    frame.render_widget(Line::from(first).style(bold), l1);
    frame.render_widget(Line::from(second), l2);
    let width = usize::from(spark.width.saturating_sub(1));
    let recent = &watched.history[watched.history.len().saturating_sub(width)..];
    frame.render_widget(
        Sparkline::default()
            .data(recent)
            .style(Style::new().fg(Color::Cyan)),
        spark,
    );
    frame.render_widget(
        Line::from(
            "gap [m], v [m/s], a u [m/s^2], age [ticks], solve [us]; the smallest gap above",
        ),
        units,
    );
    table(frame, snap, body, scroll);
}

fn table(frame: &mut Frame, snap: &Snapshot, area: Rect, scroll: usize) {
    let rows = snap.vehicles.iter().skip(scroll).map(|v| {
        let style = if v.watchdog || v.gap.is_some_and(|g| g < 0.0) {
            Style::new().fg(Color::Red)
        } else if v.mode != 0 || v.shield == Some(true) {
            Style::new().fg(Color::Yellow)
        } else {
            Style::new()
        };
        Row::new(cells(v)).style(style)
    });
    let widths = WIDTHS.map(Constraint::Min);
    let table = Table::new(rows, widths)
        .header(Row::new(COLUMNS).style(Style::new().add_modifier(Modifier::UNDERLINED)))
        .column_spacing(1);
    frame.render_widget(table, area);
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

/// The live view of one run in the terminal.
pub(crate) struct TableView {
    // The terminal before the guard: fields drop in order, and the guard restores last.
    terminal: DefaultTerminal,
    run_id: String,
    latest: Option<Snapshot>,
    watched: Watched,
    scroll: usize,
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
            watched: Watched::default(),
            scroll: 0,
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

    /// The last frame as text, one line per terminal row (trailing blanks and rows
    /// dropped): what is printed on the main screen once the view is gone.
    pub fn final_frame(&self) -> String {
        let size = self.terminal.size().unwrap_or_default();
        render(
            size.width.max(20),
            size.height.max(HEAD_LINES + 2),
            &self.run_id,
            self.latest.as_ref(),
            &self.watched,
            self.scroll,
        )
    }

    fn redraw(&mut self) -> Result<(), MonitorError> {
        let (run_id, latest, watched, scroll) = (
            &self.run_id,
            self.latest.as_ref(),
            &self.watched,
            self.scroll,
        );
        self.terminal
            .draw(|frame| draw(frame, run_id, latest, watched, scroll))?;
        self.dirty = false;
        Ok(())
    }

    /// Rows of the table the terminal can show.
    fn visible_rows(&self) -> usize {
        let height = self.terminal.size().map_or(24, |s| s.height);
        usize::from(height.saturating_sub(HEAD_LINES + 1)).max(1)
    }

    fn scroll_by(&mut self, rows: isize) {
        let vehicles = self.latest.as_ref().map_or(0, |s| s.vehicles.len());
        let last = vehicles.saturating_sub(self.visible_rows());
        self.scroll = self.scroll.saturating_add_signed(rows).min(last);
        self.dirty = true;
    }
}

/// `draw` on an off-screen buffer of `width` x `height`, as text.
pub(crate) fn render(
    width: u16,
    height: u16,
    run_id: &str,
    latest: Option<&Snapshot>,
    watched: &Watched,
    scroll: usize,
) -> String {
    let Ok(mut terminal) = Terminal::new(TestBackend::new(width, height));
    if terminal
        .draw(|f| draw(f, run_id, latest, watched, scroll))
        .is_err()
    {
        return String::new();
    }
    let buffer = terminal.backend().buffer();
    let symbols: Vec<&str> = buffer
        .content()
        .iter()
        .map(ratatui::buffer::Cell::symbol)
        .collect();
    let lines: Vec<String> = symbols
        .chunks(usize::from(width))
        .map(|l| l.concat().trim_end().to_string())
        .collect();
    let used = lines
        .iter()
        .rposition(|l| !l.is_empty())
        .map_or(0, |i| i + 1);
    lines[..used].join("\n") + "\n"
}

impl View for TableView {
    fn tick(&mut self, snap: &Snapshot) -> Result<(), MonitorError> {
        // Every tick is counted; only the newest of a batch is drawn (drawing is slow).
        self.watched.observe(snap);
        self.latest = Some(snap.clone());
        self.dirty = true;
        Ok(())
    }

    fn idle(&mut self) -> Result<Option<i32>, MonitorError> {
        while event::poll(Duration::ZERO)? {
            match event::read()? {
                Event::Key(key) if key.kind != KeyEventKind::Release => {
                    let page = self.visible_rows() as isize;
                    match key.code {
                        KeyCode::Char('c') if key.modifiers.contains(KeyModifiers::CONTROL) => {
                            return Ok(Some(130))
                        }
                        KeyCode::Char('q' | 'Q') | KeyCode::Esc => return Ok(Some(0)),
                        KeyCode::Down => self.scroll_by(1),
                        KeyCode::Up => self.scroll_by(-1),
                        KeyCode::PageDown => self.scroll_by(page),
                        KeyCode::PageUp => self.scroll_by(-page),
                        _ => {}
                    }
                }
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

    fn watched(snaps: &[&Snapshot]) -> Watched {
        let mut w = Watched::default();
        snaps.iter().for_each(|s| w.observe(s));
        w
    }

    #[test]
    fn a_long_run_id_gives_way_to_its_name_so_the_header_keeps_its_time() {
        let long = format!("{}-01maesz1k2gqjcq3v0jvfxvmf5", "n".repeat(37));
        let snap = Snapshot::from_msg(&long, &msg(42, 3)).unwrap();
        let w = watched(&[&snap]);
        for (width, shown) in [(80, "n".repeat(37)), (120, long.clone())] {
            let text = render(width, 24, &long, Some(&snap), &w, 0);
            let first = text.lines().next().unwrap();
            let want = format!("run {shown}  t 4.3 s  tick 42");
            assert!(first.starts_with(&want), "{width}: {first}");
            assert!(first.trim_end().ends_with("q quits"), "{width}: {first}");
        }
    }

    #[test]
    fn at_80x24_the_frame_shows_time_gap_and_every_column() {
        let mut snap = Snapshot::from_msg("c3-1a2b", &msg(42, 3)).unwrap();
        snap.vehicles[2].watchdog = true;
        let w = watched(&[&snap]);
        let text = render(80, 24, "c3-1a2b", Some(&snap), &w, 0);
        let lines: Vec<&str> = text.lines().collect();
        assert!(lines.iter().all(|l| l.chars().count() <= 80), "{text}");
        assert!(lines[0].contains("run c3-1a2b  t 4.3 s  tick 42"), "{text}");
        assert!(
            lines[1].contains("smallest gap 11.00 m (f1, tick 42)"),
            "{text}"
        );
        assert!(lines[1].contains("delivered 75.0 %") && lines[1].contains("collisions 0"));
        let header = lines[HEAD_LINES as usize];
        for column in COLUMNS {
            assert!(header.contains(column), "no {column} in {text}");
        }
        let rows = &lines[HEAD_LINES as usize + 1..];
        assert!(
            rows[0].starts_with("0 lead") && rows[0].contains(" - "),
            "{text}"
        );
        assert!(
            rows[1].contains("11.00") && rows[1].contains("21.00"),
            "{text}"
        );
        assert!(rows[2].contains("WDOG"), "{text}");
    }

    #[test]
    fn a_wider_terminal_gets_wider_columns_and_the_smallest_gap_is_remembered() {
        let near = Snapshot::from_msg("r", &msg(5, 3)).unwrap();
        let mut far = Snapshot::from_msg("r", &msg(6, 3)).unwrap();
        far.vehicles[1].gap = Some(30.0);
        far.vehicles[2].gap = Some(40.0);
        let w = watched(&[&near, &far]);
        assert_eq!(w.smallest, Some((11.0, 1, 5)));
        let narrow = render(80, 24, "r", Some(&far), &w, 0);
        let wide = render(160, 24, "r", Some(&far), &w, 0);
        let width = |t: &str| t.lines().map(|l| l.chars().count()).max().unwrap_or(0);
        assert!(width(&wide) > width(&narrow), "{wide}");
        // Scrolled by one: the leader's row is gone.
        let scrolled = render(80, 24, "r", Some(&far), &w, 1);
        assert!(!scrolled.contains("0 lead"), "{scrolled}");
    }

    #[test]
    fn before_the_first_tick_the_header_says_so() {
        let text = render(80, 24, "r", None, &Watched::default(), 0);
        assert!(text
            .lines()
            .next()
            .unwrap()
            .contains("waiting for the next tick"));
    }
}
