//! Plain-text form of a `ComparisonTable` (aligned columns) and its computed one-line verdict: per column, which
//! method (not counting the unrelaxed input) has the best value, with ties listed. Change of span spacing against
//! the input only counts as a score in modeling mode (rest = input), where keeping the input's spacing is the goal.

use crate::compare::{ComparisonTable, INPUT, MethodResult};

/// Relative tolerance under which two real values count as a tie.
const TIE: f64 = 0.02;

/// One column that has a winner: its label, how a row scores (lower is better; `None` = not measured), and how the
/// value prints.
struct Column {
    label: &'static str,
    score: fn(&MethodResult) -> Option<f64>,
    exact: bool,
}

const COLUMNS: [Column; 9] = [
    Column { label: "edge err", score: |r| Some(r.edge_error), exact: false },
    Column { label: "joint err", score: |r| r.joint_edge_error, exact: false },
    Column { label: "rigid moved", score: |r| r.rigid_moved, exact: false },
    Column { label: "inverted", score: |r| Some(r.inverted_faces as f64), exact: true },
    Column { label: "|vol change|", score: |r| r.volume_change.map(f64::abs), exact: false },
    Column { label: "span var", score: |r| Some(r.span_variation), exact: false },
    Column { label: "span vs in", score: |r| Some(r.span_variation_input), exact: false },
    Column { label: "truth dist", score: |r| r.truth_distance, exact: false },
    Column { label: "time", score: |r| Some(r.wall_ms), exact: false },
];

fn fmt_value(v: f64, exact: bool) -> String {
    if exact { format!("{v:.0}") } else { format!("{v:.4}") }
}

/// The labels of the rows (input excluded, failed rows excluded) that are best on a column, and the best value.
pub(crate) fn winners(table: &ComparisonTable, label: &str) -> Option<(Vec<String>, f64)> {
    let column = COLUMNS.iter().find(|c| c.label == label)?;
    let scored: Vec<(&str, f64)> = table
        .rows
        .iter()
        .filter(|r| r.method != INPUT && r.error.is_none())
        .filter_map(|r| (column.score)(r).filter(|v| v.is_finite()).map(|v| (r.method.as_str(), v)))
        .collect();
    let best = scored.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
    if !best.is_finite() {
        return None;
    }
    let tied = |v: f64| if column.exact { v == best } else { v <= best + (TIE * best.abs()).max(1e-12) };
    Some((scored.iter().filter(|s| tied(s.1)).map(|s| s.0.to_string()).collect(), best))
}

/// The computed verdict line of a table.
pub(crate) fn verdict(table: &ComparisonTable) -> String {
    let input = table.row(INPUT);
    let parts: Vec<String> = COLUMNS
        .iter()
        .filter(|c| c.label != "span vs in" || table.modeling)
        .filter_map(|c| {
            let (names, best) = winners(table, c.label)?;
            let who = if names.len() == 1 { names[0].clone() } else { format!("tie {}", names.join(", ")) };
            let context = match (c.label, input.and_then(|r| (c.score)(r))) {
                ("time", _) | (_, None) => String::new(),
                (_, Some(v)) => format!(", input {}", fmt_value(v, c.exact)),
            };
            Some(format!("{}: {} ({}{})", c.label, who, fmt_value(best, c.exact), context))
        })
        .collect();
    format!("best per column: {}", parts.join("; "))
}

impl ComparisonTable {
    /// Aligned plain-text table with a header and the verdict line.
    pub fn to_text(&self) -> String {
        let head = [
            "method",
            "edge err",
            "edge max",
            "joint err",
            "rigid moved",
            "inverted",
            "vol change",
            "span var",
            "span vs in",
            "truth dist",
            "max disp",
            "ms",
        ];
        let opt = |v: Option<f64>, d: usize| v.map_or("-".to_string(), |v| format!("{v:.d$}"));
        let body: Vec<[String; 12]> = self
            .rows
            .iter()
            .map(|r| {
                [
                    if r.error.is_some() { format!("{} (failed)", r.method) } else { r.method.clone() },
                    format!("{:.4}", r.edge_error),
                    format!("{:.3}", r.edge_error_max),
                    opt(r.joint_edge_error, 4),
                    opt(r.rigid_moved, 4),
                    r.inverted_faces.to_string(),
                    r.volume_change.map_or("-".to_string(), |v| format!("{:+.2}%", 100.0 * v)),
                    format!("{:.4}", r.span_variation),
                    format!("{:.4}", r.span_variation_input),
                    opt(r.truth_distance, 4),
                    format!("{:.3}", r.max_displacement),
                    format!("{:.1}", r.wall_ms),
                ]
            })
            .collect();
        let widths: Vec<usize> = (0..head.len())
            .map(|c| body.iter().map(|r| r[c].len()).chain([head[c].len()]).max().unwrap_or(0))
            .collect();
        let line = |cells: &[String]| {
            let mut s = String::new();
            for (c, cell) in cells.iter().enumerate() {
                if c == 0 {
                    s.push_str(&format!("{cell:<w$}", w = widths[0]));
                } else {
                    s.push_str(&format!("  {cell:>w$}", w = widths[c]));
                }
            }
            s.trim_end().to_string()
        };
        let mut out = format!(
            "{}: {}\nreference: {}; {} iterations; {} points, {} faces\n",
            self.scenario, self.description, self.reference, self.iterations, self.points, self.faces
        );
        out.push_str(&line(&head.map(String::from)));
        out.push('\n');
        out.push_str(&line(&widths.iter().map(|w| "-".repeat(*w)).collect::<Vec<_>>()));
        out.push('\n');
        for row in &body {
            out.push_str(&line(row));
            out.push('\n');
        }
        for r in self.rows.iter().filter(|r| r.error.is_some()) {
            out.push_str(&format!("{} failed: {}\n", r.method, r.error.as_deref().unwrap_or("")));
        }
        out.push_str(&format!("note: {}\n", self.note));
        out
    }
}
