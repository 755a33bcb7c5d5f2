//! A policy map drawn as a standalone SVG image: one colour per action over the grid (runs of equal
//! cells merged into one rectangle), axes with ticks and the features' names and units, a legend of
//! the actions, and the episode's trajectory with its start and end marked. Text is escaped, so
//! remote environments' names are safe to draw.

use std::fmt::Write;

use super::policy_map::PolicyMap;
use crate::env::EnvSpec;

/// Okabe–Ito colours (distinguishable with the common colour-vision deficiencies), by action.
const PALETTE: [&str; 8] = [
    "#56B4E9", "#E69F00", "#009E73", "#F0E442", "#0072B2", "#D55E00", "#CC79A7", "#999999",
];
const PLOT: f64 = 480.0;
const LEFT: f64 = 80.0;
const TOP: f64 = 50.0;
const LEGEND_WIDTH: f64 = 190.0;

/// The SVG of `map` for an environment, titled `title`.
pub fn render(map: &PolicyMap, spec: &EnvSpec, title: &str) -> String {
    let width = LEFT + PLOT + 30.0 + LEGEND_WIDTH;
    let height = TOP + PLOT + 70.0;
    let mut svg = String::new();
    let _ = write!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="12" data-x="{}" data-y="{}">"#,
        escape(spec.observations[map.x].name),
        escape(spec.observations[map.y].name),
    );
    let _ = write!(
        svg,
        r#"<rect width="{width}" height="{height}" fill="white"/><text x="{LEFT}" y="22" font-size="14" font-weight="bold">{}</text>"#,
        escape(title)
    );
    let cell = PLOT / map.resolution as f64;
    let _ = write!(svg, r#"<g id="cells" shape-rendering="crispEdges">"#);
    for row in 0..map.resolution {
        let cells = &map.actions[row * map.resolution..(row + 1) * map.resolution];
        let y = TOP + PLOT - (row + 1) as f64 * cell;
        let mut start = 0;
        while start < cells.len() {
            let action = cells[start];
            let end = cells[start..]
                .iter()
                .position(|&a| a != action)
                .map_or(cells.len(), |n| start + n);
            let _ = write!(
                svg,
                r#"<rect x="{:.2}" y="{y:.2}" width="{:.2}" height="{cell:.2}" fill="{}"/>"#,
                LEFT + start as f64 * cell,
                (end - start) as f64 * cell,
                colour(action)
            );
            start = end;
        }
    }
    svg.push_str("</g>");
    let _ = write!(
        svg,
        r##"<rect x="{LEFT}" y="{TOP}" width="{PLOT}" height="{PLOT}" fill="none" stroke="#333"/>"##
    );
    axes(&mut svg, map, spec);
    trajectory(&mut svg, map);
    legend(&mut svg, map, spec);
    svg.push_str("</svg>");
    svg
}

fn colour(action: usize) -> &'static str {
    PALETTE[action % PALETTE.len()]
}

fn to_px(value: f32, range: [f32; 2]) -> f64 {
    f64::from((value - range[0]) / (range[1] - range[0])) * PLOT
}

fn axes(svg: &mut String, map: &PolicyMap, spec: &EnvSpec) {
    for k in 0..=4 {
        let share = k as f32 / 4.0;
        let xv = map.x_range[0] + share * (map.x_range[1] - map.x_range[0]);
        let yv = map.y_range[0] + share * (map.y_range[1] - map.y_range[0]);
        let px = LEFT + f64::from(share) * PLOT;
        let py = TOP + PLOT - f64::from(share) * PLOT;
        let _ = write!(
            svg,
            r##"<line x1="{px:.1}" y1="{b}" x2="{px:.1}" y2="{b2}" stroke="#333"/><text x="{px:.1}" y="{t}" text-anchor="middle">{}</text>"##,
            tick(xv),
            b = TOP + PLOT,
            b2 = TOP + PLOT + 5.0,
            t = TOP + PLOT + 18.0,
        );
        let _ = write!(
            svg,
            r##"<line x1="{l}" y1="{py:.1}" x2="{LEFT}" y2="{py:.1}" stroke="#333"/><text x="{t}" y="{py:.1}" text-anchor="end" dominant-baseline="middle">{}</text>"##,
            tick(yv),
            l = LEFT - 5.0,
            t = LEFT - 8.0,
        );
    }
    let _ = write!(
        svg,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        LEFT + PLOT / 2.0,
        TOP + PLOT + 40.0,
        escape(&feature_label(spec, map.x))
    );
    let _ = write!(
        svg,
        r#"<text transform="translate(18 {}) rotate(-90)" text-anchor="middle">{}</text>"#,
        TOP + PLOT / 2.0,
        escape(&feature_label(spec, map.y))
    );
}

fn feature_label(spec: &EnvSpec, feature: usize) -> String {
    let f = &spec.observations[feature];
    if f.unit.is_empty() {
        f.name.to_string()
    } else {
        format!("{} ({})", f.name, f.unit)
    }
}

/// A tick label: three significant digits, as rules print numbers.
fn tick(value: f32) -> String {
    crate::encode::fmt(f64::from(value))
}

fn trajectory(svg: &mut String, map: &PolicyMap) {
    let points: Vec<(f64, f64)> = map
        .trajectory
        .iter()
        .map(|p| {
            (
                LEFT + to_px(p.x, map.x_range),
                TOP + PLOT - to_px(p.y, map.y_range),
            )
        })
        .collect();
    let (Some(first), Some(last)) = (points.first(), points.last()) else {
        return;
    };
    let path: Vec<String> = points
        .iter()
        .map(|(x, y)| format!("{x:.1},{y:.1}"))
        .collect();
    let path = path.join(" ");
    let _ = write!(
        svg,
        r##"<g id="trajectory"><polyline points="{path}" fill="none" stroke="white" stroke-width="4" stroke-opacity="0.8"/><polyline points="{path}" fill="none" stroke="#111" stroke-width="1.5"/><circle cx="{:.1}" cy="{:.1}" r="5" fill="#111" stroke="white"/><rect x="{:.1}" y="{:.1}" width="9" height="9" fill="white" stroke="#111" stroke-width="2"/></g>"##,
        first.0,
        first.1,
        last.0 - 4.5,
        last.1 - 4.5,
    );
}

fn legend(svg: &mut String, map: &PolicyMap, spec: &EnvSpec) {
    let x = LEFT + PLOT + 30.0;
    let mut y = TOP + 10.0;
    let _ = write!(
        svg,
        r#"<text x="{x}" y="{y}" font-weight="bold">action</text>"#
    );
    for (action, name) in spec.actions.iter().enumerate() {
        y += 22.0;
        let _ = write!(
            svg,
            r##"<rect x="{x}" y="{:.1}" width="14" height="14" fill="{}" stroke="#333"/><text x="{}" y="{y:.1}" dominant-baseline="middle">{}</text>"##,
            y - 7.0,
            colour(action),
            x + 20.0,
            escape(name)
        );
    }
    y += 34.0;
    let _ = write!(
        svg,
        r##"<circle cx="{}" cy="{y:.1}" r="5" fill="#111"/><text x="{}" y="{y:.1}" dominant-baseline="middle">episode start</text>"##,
        x + 7.0,
        x + 20.0
    );
    y += 20.0;
    let _ = write!(
        svg,
        r##"<rect x="{}" y="{:.1}" width="9" height="9" fill="white" stroke="#111" stroke-width="2"/><text x="{}" y="{y:.1}" dominant-baseline="middle">end (return {})</text>"##,
        x + 2.5,
        y - 4.5,
        x + 20.0,
        tick(map.episode_return as f32)
    );
    y += 30.0;
    let _ = write!(
        svg,
        r#"<text x="{x}" y="{y:.1}" font-weight="bold">others held at</text>"#
    );
    for (feature, value) in map.held.iter().enumerate() {
        if feature == map.x || feature == map.y {
            continue;
        }
        y += 18.0;
        let _ = write!(
            svg,
            r#"<text x="{x}" y="{y:.1}">{} = {}</text>"#,
            escape(spec.observations[feature].name),
            tick(*value)
        );
    }
}

/// `text` with XML's special characters escaped.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::policy_map::TrajectoryPoint;

    #[test]
    fn cells_merge_into_runs_and_text_is_escaped() {
        let spec = crate::env::spec("CartPole-v1").unwrap();
        let map = PolicyMap {
            x: 2,
            y: 3,
            x_range: [-0.2, 0.2],
            y_range: [-1.0, 1.0],
            resolution: 2,
            actions: vec![0, 0, 0, 1],
            held: vec![0.0; 4],
            trajectory: vec![
                TrajectoryPoint {
                    x: 0.0,
                    y: 0.0,
                    action: 0,
                },
                TrajectoryPoint {
                    x: 0.1,
                    y: 0.5,
                    action: 1,
                },
            ],
            episode_return: 2.0,
            sensitivity: vec![0.0, 0.0, 1.0, 0.5],
        };
        let svg = render(&map, spec, "a <b> & \"c\"");
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>"));
        assert!(svg.contains("a &lt;b&gt; &amp; &quot;c&quot;"));
        let cells = &svg[svg.find(r#"<g id="cells""#).unwrap()..];
        let cells = &cells[..cells.find("</g>").unwrap()];
        // The bottom row is one run of action 0; the top row a run of 0 and a run of 1.
        assert_eq!(cells.matches("<rect").count(), 3);
        assert!(svg.contains("pole_angle"));
        assert!(svg.contains("cart_position = 0"));
        assert!(svg.contains(r#"<g id="trajectory">"#));
    }

    #[test]
    fn ticks_keep_three_significant_digits() {
        assert_eq!(tick(0.0), "0");
        assert_eq!(tick(0.2096), "0.21");
        assert_eq!(tick(12.57), "12.6");
        assert_eq!(tick(-500.0), "-500");
    }
}
