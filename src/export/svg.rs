//! One story's plan as SVG: rooms filled lightly with their areas, walls
//! shaded by their support (darker: more inliers) and dashed where they
//! are taken to run on to the walls they meet, openings drawn over them,
//! ceilings' extent, scanner positions, a scale bar. y points up in the project frame, down in SVG.

use std::fmt::Write;

use crate::fit::{OpeningKind, Plan, PlanRoom, PlanWall};

const MARGIN: f64 = 2.0;
const PX_PER_M: f64 = 40.0;

pub fn render(plan: &Plan, story: usize) -> String {
    let mut c = Canvas::new(plan);
    c.header(plan, story);
    for ceiling in plan.ceilings.iter().filter(|c| c.story == story) {
        c.ceiling(ceiling.bbox);
    }
    for room in plan.rooms_of(story) {
        c.room(room);
    }
    let max_support = plan
        .walls
        .iter()
        .map(|w| w.inliers)
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    for wall in plan.walls_of(story) {
        c.wall(wall, story, max_support);
    }
    for setup in &plan.setups {
        let _ = writeln!(
            c.s,
            r##"<circle class="setup" cx="{:.1}" cy="{:.1}" r="8" fill="#d62728"><title>setup {}</title></circle>"##,
            c.px(setup.position[0]),
            c.py(setup.position[1]),
            setup.id
        );
    }
    for room in plan.rooms_of(story) {
        let [x, y] = room.label_point();
        let _ = writeln!(
            c.s,
            r##"<text class="room-area" x="{:.1}" y="{:.1}" font-size="14" text-anchor="middle" fill="#2d6a2d">{}</text>"##,
            c.px(x),
            c.py(y),
            room.area_label()
        );
    }
    c.scale_bar();
    c.s.push_str("</svg>\n");
    c.s
}

/// The SVG being written, and where plan coordinates land on it.
struct Canvas {
    s: String,
    /// The plan's extent, `[x0, y0, x1, y1]`.
    extent: [f64; 4],
    /// Width and height in pixels.
    size: [f64; 2],
}

impl Canvas {
    fn new(plan: &Plan) -> Canvas {
        let [x0, y0, x1, y1] = plan.extent;
        let size = [
            (x1 - x0 + 2.0 * MARGIN) * PX_PER_M,
            (y1 - y0 + 2.0 * MARGIN) * PX_PER_M,
        ];
        Canvas {
            s: String::new(),
            extent: plan.extent,
            size,
        }
    }

    fn px(&self, x: f64) -> f64 {
        (x - self.extent[0] + MARGIN) * PX_PER_M
    }

    fn py(&self, y: f64) -> f64 {
        (self.extent[3] - y + MARGIN) * PX_PER_M
    }

    /// The `<svg>` element, a white ground and the story's title.
    fn header(&mut self, plan: &Plan, story: usize) {
        let [w, h] = self.size;
        let _ = writeln!(
            self.s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.1} {h:.1}" font-family="sans-serif">"#
        );
        let _ = writeln!(self.s, r#"<rect width="100%" height="100%" fill="white"/>"#);
        let name = plan
            .stories
            .iter()
            .find(|st| st.index == story)
            .map(|st| format!("story {story}, ceiling {:.2} m", st.ceiling_z))
            .unwrap_or_default();
        let _ = writeln!(
            self.s,
            r#"<text x="10" y="24" font-size="18">{name} ({} method)</text>"#,
            plan.method
        );
    }

    /// A ceiling's extent, dashed.
    fn ceiling(&mut self, [cx0, cy0, cx1, cy1]: [f64; 4]) {
        let (x, y) = (self.px(cx0), self.py(cy1));
        let _ = writeln!(
            self.s,
            r##"<rect class="ceiling" x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="#fff3c4" stroke="#e0c060" stroke-dasharray="6 4"/>"##,
            x,
            y,
            (cx1 - cx0) * PX_PER_M,
            (cy1 - cy0) * PX_PER_M
        );
    }

    /// A room, filled lightly.
    fn room(&mut self, room: &PlanRoom) {
        let points: Vec<String> = room
            .polygon
            .iter()
            .map(|p| format!("{:.1},{:.1}", self.px(p[0]), self.py(p[1])))
            .collect();
        let _ = writeln!(
            self.s,
            r##"<polygon class="room" data-id="{}" points="{}" fill="#dcefdc" fill-opacity="0.7" stroke="none"><title>room {} ({}, confidence {:.2})</title></polygon>"##,
            room.id,
            points.join(" "),
            room.id,
            room.area_label(),
            room.confidence
        );
    }

    /// A wall shaded by its support, where it is taken to run on, its
    /// unseen stretches and its openings.
    fn wall(&mut self, wall: &PlanWall, story: usize, max_support: f64) {
        // Support on a log scale: 10 points light grey, the best wall black.
        let t = ((wall.inliers.max(1) as f64).ln() / max_support.ln().max(1e-9)).clamp(0.0, 1.0);
        let grey = (200.0 * (1.0 - t)) as u8;
        self.line(
            &format!(r#"class="wall" data-id="{}""#, wall.id),
            [wall.start, wall.end],
            &format!(
                r#"stroke="rgb({grey},{grey},{grey})" stroke-width="6" stroke-linecap="square"><title>wall {} ({} inliers, rms {:.1} mm)</title></line>"#,
                wall.id,
                wall.inliers,
                wall.rms * 1000.0
            ),
        );
        // Where the rooms take the wall to run on past its fitted ends, to
        // the walls it meets: inferred, drawn thin and dashed.
        for r in wall.reach.iter().filter(|r| r.story == story) {
            for (from, to) in [(r.start, wall.start), (wall.end, r.end)] {
                if (to[0] - from[0]).hypot(to[1] - from[1]) > 0.05 {
                    self.line(
                        r#"class="inferred""#,
                        [from, to],
                        &format!(
                            r##"stroke="#888" stroke-width="2" stroke-dasharray="4 4"><title>wall {} inferred here</title></line>"##,
                            wall.id
                        ),
                    );
                }
            }
        }
        // Stretches no beam reached: the wall is assumed there, drawn dashed.
        let len = (wall.end[0] - wall.start[0])
            .hypot(wall.end[1] - wall.start[1])
            .max(1e-9);
        let along = |u: f64| {
            let t = u / len;
            [
                wall.start[0] + t * (wall.end[0] - wall.start[0]),
                wall.start[1] + t * (wall.end[1] - wall.start[1]),
            ]
        };
        for gap in &wall.unseen {
            self.line(
                r#"class="unseen""#,
                [along(gap[0]), along(gap[1])],
                r#"stroke="white" stroke-width="4" stroke-dasharray="6 6"><title>not seen</title></line>"#,
            );
        }
        for o in &wall.openings {
            let colour = match o.kind {
                OpeningKind::Window => "#3b8fd9",
                OpeningKind::Door => "#e08a1e",
            };
            let tail = format!(r#"stroke="{colour}" stroke-width="10"/>"#);
            self.line(r#"class="opening""#, [o.start, o.end], &tail);
        }
    }

    /// `<line {head} x1 y1 x2 y2 {tail}`: a segment of the plan, `tail`
    /// closing the element.
    fn line(&mut self, head: &str, [from, to]: [[f64; 2]; 2], tail: &str) {
        let [a, b] = [self.at(from), self.at(to)];
        let _ = writeln!(
            self.s,
            r#"<line {head} x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" {tail}"#,
            a[0], a[1], b[0], b[1]
        );
    }

    /// A plan point in pixels.
    fn at(&self, p: [f64; 2]) -> [f64; 2] {
        [self.px(p[0]), self.py(p[1])]
    }

    /// The largest round length under a quarter of the width.
    fn scale_bar(&mut self) {
        let width_m = self.extent[2] - self.extent[0] + 2.0 * MARGIN;
        let bar = [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0]
            .into_iter()
            .rev()
            .find(|b| *b <= width_m / 4.0)
            .unwrap_or(1.0);
        let (bx, by) = (20.0, self.size[1] - 20.0);
        let _ = writeln!(
            self.s,
            r#"<g class="scale"><line x1="{bx}" y1="{by}" x2="{:.1}" y2="{by}" stroke="black" stroke-width="4"/><text x="{bx}" y="{:.1}" font-size="16">{bar} m</text></g>"#,
            bx + bar * PX_PER_M,
            by - 8.0
        );
    }
}
