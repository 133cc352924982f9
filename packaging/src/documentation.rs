//! `documentation/index.html` of the FMU (FMI 2.0 §2.3): the interface written from
//! the variable table, the status and event policy from the event table, how to teach
//! and execute, and the library file format taken from the `library` module's own
//! documentation, so none of it can drift from the code.

use std::fmt::Write;

use fmi2_cs::model::{Causality, Start, Variability};
use gpdmp_fmu::event::{Event, NO_EVENT};
use gpdmp_fmu::variables::Variable;

use crate::model_description::MODEL_NAME;

/// The `library` module's source: its `# File format` doc section is the format's
/// specification.
const LIBRARY_SOURCE: &str = include_str!("../../fmu/core/src/library.rs");

/// Escapes text for HTML element content and attribute values.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Every other piece of `text` between `marker`s wrapped in `<tag>`.
fn spans(text: &str, marker: &str, tag: &str) -> String {
    text.split(marker)
        .enumerate()
        .map(|(i, part)| {
            if i % 2 == 1 {
                format!("<{tag}>{part}</{tag}>")
            } else {
                part.to_owned()
            }
        })
        .collect()
}

/// Inline Markdown code spans (`` `x` ``) and bold (`**x**`) as HTML in escaped
/// text; rustdoc's link brackets around code spans are dropped.
fn inline(text: &str) -> String {
    let text = escape(&text.replace("[`", "`").replace("`]", "`"));
    spans(&spans(&text, "**", "strong"), "`", "code")
}

/// The library module's doc comment from its `# File format` section on, as HTML:
/// headings, paragraphs, bullet lists (continuation lines folded in) and the JSON
/// example.
fn library_format() -> String {
    let lines: Vec<&str> = LIBRARY_SOURCE
        .lines()
        .map_while(|l| l.strip_prefix("//!"))
        .map(|l| l.strip_prefix(' ').unwrap_or(l))
        .skip_while(|l| !l.starts_with("# File format"))
        .collect();
    let mut html = String::new();
    let mut blocks: Vec<String> = Vec::new();
    let mut in_code = false;
    for line in lines.iter().skip(1) {
        if line.starts_with("```") {
            if in_code {
                html.push_str("</pre>\n");
            } else {
                flush(&mut html, &mut blocks);
                html.push_str("<pre>");
            }
            in_code = !in_code;
        } else if in_code {
            let _ = writeln!(html, "{}", escape(line));
        } else if line.is_empty() {
            flush(&mut html, &mut blocks);
        } else if let Some(title) = line.strip_prefix("# ") {
            flush(&mut html, &mut blocks);
            let _ = writeln!(html, "<h3>{}</h3>", inline(title));
        } else if let Some(item) = line.strip_prefix("- ") {
            blocks.push(format!("- {item}"));
        } else if let Some(last) = blocks.last_mut() {
            last.push(' ');
            last.push_str(line.trim());
        } else {
            blocks.push(line.trim().to_owned());
        }
    }
    flush(&mut html, &mut blocks);
    html
}

/// Writes the collected lines as a list (if they are items) or a paragraph.
fn flush(html: &mut String, blocks: &mut Vec<String>) {
    if blocks.is_empty() {
        return;
    }
    if blocks[0].starts_with("- ") {
        html.push_str("<ul>\n");
        for item in blocks.iter() {
            let _ = writeln!(html, "<li>{}</li>", inline(&item[2..]));
        }
        html.push_str("</ul>\n");
    } else {
        let _ = writeln!(html, "<p>{}</p>", inline(&blocks.join(" ")));
    }
    blocks.clear();
}

fn kind(v: &Variable) -> String {
    let causality = match v.causality {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
    };
    let variability = match v.variability {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    };
    format!("{:?} {causality} ({variability})", v.value_type())
}

fn start(v: &Variable) -> String {
    match &v.start {
        Start::Real(x) => x.to_string(),
        Start::Integer(x) => x.to_string(),
        Start::Boolean(x) => x.to_string(),
        Start::String(x) => format!("\"{}\"", escape(x)),
        Start::None(_) => String::new(),
    }
}

const POLICY: &str = r#"<h2>Status and event policy</h2>
<p><code>fmi2DoStep</code> returns <code>fmi2OK</code> whenever the step was computed to
its end. A command the learner refuses (a goal out of reach, a goal quaternion that is no
rotation, <code>execute</code> while teaching) and a demonstration it rejects (too short,
not moving, not finite) do not fail the step: the arm is held, a line is logged (status
<code>fmi2Warning</code>, category <code>logStatusWarning</code>) and the learner reports
it in two outputs a master can read after every step:
<code>event</code>, the code of the latest event (NO_EVENT before the first), and
<code>event_count</code>, which rises by one with every event, so a rise since the last
step means that step refused something.</p>
<p><code>fmi2Error</code> answers calls that are wrong (a call the state machine of
FMI 2.0 §4.2.4 does not allow, an unknown value reference, a value that is not finite or
out of range: the old value is kept) and an initialisation that cannot be done (no URDF,
an unreadable library), which leaves the instance in the error state until
<code>fmi2Reset</code>. <code>fmi2Fatal</code> answers an internal error (a caught panic).
A demonstration that cannot be saved to <code>library_path</code> does not fail its step
either: it is logged with status <code>fmi2Error</code> (category
<code>logStatusError</code>), <code>library_saved</code> turns false, the demonstration
stays in memory and is saved with the next one, and <code>fmi2Terminate</code> tries once
more and answers <code>fmi2Error</code> if demonstrations would be lost with the instance.
<code>fmi2Discard</code> is never returned by <code>fmi2DoStep</code>: it would mean that
only part of the step was computed. Outputs change only inside <code>fmi2DoStep</code>,
so no output depends directly on an input (<code>ModelStructure/Outputs</code> declare
<code>dependencies=""</code>); in Initialization Mode every read computes the outputs from
the parameters and inputs set so far, with the dependencies declared in
<code>InitialUnknowns</code>.</p>
"#;

const USAGE: &str = r#"<h2>How to teach and execute</h2>
<ol>
<li>Set the parameters in Initialization Mode (<code>library_path</code> to keep what is
learned across runs) and connect the arm's measured joint positions to
<code>q_meas[1..7]</code> and <code>q_ref[1..7]</code> to its position servos. From
Initialization Mode on, <code>q_ref</code> holds <code>q_meas</code> and
<code>x_ref</code> is the hand pose of <code>q_meas</code>.</li>
<li>Set the goal (<code>goal.x/.y/.z</code> and the hand orientation
<code>goal.qw/.qx/.qy/.qz</code>). After the next step <code>uncertainty</code> and
<code>confident</code> are those of the goal (Eq. 5 of Maeda et al., CoRL 2017).</li>
<li>Raise <code>execute</code> (a rising edge counts). If the goal is confident, a
movement of <code>duration</code> seconds starts: <code>executing</code> is true and
<code>q_ref</code> follows the generated trajectory; the movement ends at the
communication point where <code>duration</code> has elapsed, on the goal. If it is not
confident, <code>request_demo</code> is raised and the arm held.</li>
<li>To teach, raise <code>teach</code> and guide the arm (in hand guiding, or by
commanding it) from the start to the goal: every step records the hand, the forward
kinematics of <code>q_meas</code>. The falling edge of <code>teach</code> adds the
demonstration (its context is where the hand ended), clears <code>request_demo</code>,
updates the uncertainties and saves the library.</li>
<li>With candidate goals (<code>candidates.n</code>, <code>candidate[k].x/.y/.z</code>),
<code>candidate_u[k]</code> are their uncertainties, <code>next_request</code> the one
the <code>policy</code> asks to be demonstrated next and <code>all_confident</code> says
whether every candidate is below <code>u_trig</code> (false with no candidates).</li>
</ol>
"#;

/// The HTML text of `documentation/index.html`.
pub fn documentation(table: &[Variable], guid: &str) -> String {
    let mut html = String::new();
    let _ = write!(
        html,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>{MODEL_NAME}</title>\n<style>body{{font-family:sans-serif;max-width:60em;margin:auto}}\
         td,th{{border-bottom:1px solid #ccc;padding:2px 6px;text-align:left;vertical-align:top}}\
         table{{border-collapse:collapse}}</style>\n</head>\n<body>\n<h1>{MODEL_NAME}</h1>\n\
         <p>Active incremental learning of reaching movement primitives (Maeda, Ewerton, Osa, \
         Busch and Peters, CoRL 2017) as an FMI 2.0 Co-Simulation FMU: Gaussian processes per \
         time step map a goal to a distribution over hand trajectories; a goal whose \
         uncertainty is below <code>u_trig</code> is reached by a DMP trained on the GP mean \
         and inverse kinematics to joint references, any other goal raises a request for a \
         demonstration. GUID <code>{}</code>.</p>\n",
        escape(guid)
    );
    html.push_str(USAGE);
    html.push_str(&POLICY.replace("NO_EVENT", &NO_EVENT.to_string()));
    html.push_str("<table>\n<tr><th>event</th><th>name</th><th>meaning</th></tr>\n");
    let _ = writeln!(
        html,
        "<tr><td>{NO_EVENT}</td><td><code>none</code></td><td>no event yet</td></tr>"
    );
    for event in Event::ALL {
        let _ = writeln!(
            html,
            "<tr><td>{}</td><td><code>{}</code></td><td>{}</td></tr>",
            event.code(),
            event.name(),
            escape(event.description())
        );
    }
    html.push_str("</table>\n<h2>Interface</h2>\n<table>\n");
    html.push_str(
        "<tr><th>name</th><th>value reference</th><th>type, causality</th><th>start</th>\
         <th>unit</th><th>meaning</th></tr>\n",
    );
    for v in table {
        let _ = writeln!(
            html,
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&v.name),
            v.value_reference,
            kind(v),
            start(v),
            v.unit.unwrap_or(""),
            escape(&v.description)
        );
    }
    html.push_str("</table>\n<h2>The library file</h2>\n");
    html.push_str(&library_format());
    html.push_str("</body>\n</html>\n");
    html
}

#[cfg(test)]
mod tests {
    use super::*;
    use gpdmp_fmu::variables::{guid, table};

    #[test]
    fn lists_every_variable_and_event_and_the_file_format() {
        let table = table();
        let html = documentation(&table, &guid(&table));
        for v in &table {
            assert!(
                html.contains(&format!("<td><code>{}</code></td>", v.name)),
                "{}",
                v.name
            );
        }
        for event in Event::ALL {
            assert!(html.contains(&format!("<td><code>{}</code></td>", event.name())));
        }
        assert!(html.contains("<pre>{\n  &quot;format&quot;: &quot;gpdmp-library&quot;"));
        assert!(html.contains("<li><code>format</code>: always"));
        assert!(html.contains("<li><code>version</code>: <code>FORMAT_VERSION</code>;"));
        assert!(html.contains("<h3>Saving: atomic, shared, never weakening the file</h3>"));
        assert!(html.contains("<li><strong>Atomic.</strong> The bytes go to"));
    }

    /// The README's event table is the event enum's, row for row.
    #[test]
    fn the_readme_lists_every_event() {
        let readme = include_str!("../../README.md");
        for event in Event::ALL {
            let row = format!(
                "| {} | `{}` | {} |",
                event.code(),
                event.name(),
                event.description()
            );
            assert!(readme.contains(&row), "README.md lacks the row {row}");
        }
    }
}
