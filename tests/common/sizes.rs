//! Platoons of other sizes from a shipped config (used by the scale test and the
//! benchmarks).

/// `text` (a scenario config) with its `vehicles = ...` line replaced by `vehicles`.
/// Panics unless the config has exactly one such line.
pub fn with_vehicles(text: &str, vehicles: usize) -> String {
    let mut replaced = 0;
    let lines: Vec<String> = text
        .lines()
        .map(|line| {
            if line.starts_with("vehicles =") {
                replaced += 1;
                format!("vehicles = {vehicles}")
            } else {
                line.to_string()
            }
        })
        .collect();
    assert_eq!(replaced, 1, "one `vehicles` line in the config");
    lines.join("\n")
}
