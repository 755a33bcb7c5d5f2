//! The Prometheus text exposition format (0.0.4) of a scrape, and which format a scraper asked for.
//!
//! The registry writes OpenMetrics, which Prometheus asks for first; tools that read the classic text
//! format (`promtool check metrics`, older scrapers, `curl`) get it translated. The two differ, for
//! what Clausal exports, only in that a counter's `# HELP` and `# TYPE` lines name its sample
//! (`x_total`) rather than its family (`x`), and that OpenMetrics ends with `# EOF` and may carry
//! `# UNIT` lines.

/// The content type of OpenMetrics text.
pub const OPENMETRICS: &str = "application/openmetrics-text; version=1.0.0; charset=utf-8";
/// The content type of the Prometheus text format.
pub const TEXT: &str = "text/plain; version=0.0.4; charset=utf-8";

/// Whether an `Accept` header prefers OpenMetrics to the classic text format: its quality for
/// `application/openmetrics-text` is positive and at least the one for `text/plain`. Without one
/// (or with only `*/*`), the classic format, as Prometheus's own client libraries answer.
pub fn wants_openmetrics(accept: Option<&str>) -> bool {
    let Some(accept) = accept else {
        return false;
    };
    let mut openmetrics = 0.0_f64;
    let mut text = 0.0_f64;
    for range in accept.split(',') {
        let mut parts = range.split(';').map(str::trim);
        let media = parts.next().unwrap_or_default().to_ascii_lowercase();
        let quality = parts
            .filter_map(|p| p.strip_prefix("q=").and_then(|q| q.parse::<f64>().ok()))
            .next()
            .unwrap_or(1.0);
        match media.as_str() {
            "application/openmetrics-text" => openmetrics = openmetrics.max(quality),
            "text/plain" => text = text.max(quality),
            _ => {}
        }
    }
    openmetrics > 0.0 && openmetrics >= text
}

/// OpenMetrics text, as `prometheus-client` writes it, in the Prometheus text format.
pub fn from_openmetrics(openmetrics: &str) -> String {
    let mut out = String::with_capacity(openmetrics.len());
    let mut help: Option<&str> = None;
    for line in openmetrics.lines() {
        if line == "# EOF" || line.starts_with("# UNIT ") {
            continue;
        }
        if let Some(rest) = line.strip_prefix("# HELP ") {
            if let Some(held) = help.replace(rest) {
                push_line(&mut out, "# HELP ", held);
            }
            continue;
        }
        if let Some(rest) = line.strip_prefix("# TYPE ") {
            let (name, kind) = rest.split_once(' ').unwrap_or((rest, ""));
            let suffix = if kind == "counter" { "_total" } else { "" };
            if let Some(held) = help.take() {
                let (help_name, text) = held.split_once(' ').unwrap_or((held, ""));
                if help_name == name {
                    out.push_str(&format!("# HELP {name}{suffix} {text}\n"));
                } else {
                    push_line(&mut out, "# HELP ", held);
                }
            }
            out.push_str(&format!("# TYPE {name}{suffix} {kind}\n"));
            continue;
        }
        if let Some(held) = help.take() {
            push_line(&mut out, "# HELP ", held);
        }
        push_line(&mut out, "", line);
    }
    if let Some(held) = help {
        push_line(&mut out, "# HELP ", held);
    }
    out
}

fn push_line(out: &mut String, prefix: &str, line: &str) {
    out.push_str(prefix);
    out.push_str(line);
    out.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counters_are_named_by_their_sample_and_the_eof_goes() {
        let openmetrics = "# HELP requests Requests by route.\n# TYPE requests counter\n\
            requests_total{route=\"/\"} 3\n# HELP slots Slots.\n# TYPE slots gauge\nslots 2\n\
            # HELP latency_seconds Latency.\n# TYPE latency_seconds histogram\n# UNIT latency_seconds seconds\n\
            latency_seconds_sum 0.5\nlatency_seconds_count 1\n# EOF\n";
        assert_eq!(
            from_openmetrics(openmetrics),
            "# HELP requests_total Requests by route.\n# TYPE requests_total counter\n\
             requests_total{route=\"/\"} 3\n# HELP slots Slots.\n# TYPE slots gauge\nslots 2\n\
             # HELP latency_seconds Latency.\n# TYPE latency_seconds histogram\n\
             latency_seconds_sum 0.5\nlatency_seconds_count 1\n"
        );
    }

    #[test]
    fn openmetrics_is_served_only_to_a_scraper_that_prefers_it() {
        let prometheus = "application/openmetrics-text;version=1.0.0,application/openmetrics-text;\
            version=0.0.1;q=0.75,text/plain;version=0.0.4;q=0.5,*/*;q=0.1";
        assert!(wants_openmetrics(Some(prometheus)));
        assert!(wants_openmetrics(Some("application/openmetrics-text")));
        assert!(!wants_openmetrics(None));
        assert!(!wants_openmetrics(Some("*/*")));
        assert!(!wants_openmetrics(Some("text/plain;version=0.0.4")));
        assert!(!wants_openmetrics(Some(
            "application/openmetrics-text;q=0.2, text/plain;q=0.9"
        )));
        assert!(!wants_openmetrics(Some("application/openmetrics-text;q=0")));
    }
}
