//! Value parsers for the command line that several commands share (clap `value_parser`s):
//! `WIDTHxHEIGHT` and `NAME=VALUE`.

/// Parses `WIDTHxHEIGHT`.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT such as 1280x720, got `{s}`"))?;
    let dim = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|d| (1..=8192).contains(d))
            .ok_or_else(|| format!("expected a size of 1..8192 pixels, got `{v}` in `{s}`"))
    };
    Ok((dim(w)?, dim(h)?))
}

/// clap's parser for `--set NAME=VALUE` (the names `sweep --grid` and the GUI's sliders use).
pub fn parse_name_value(text: &str) -> Result<(String, f64), String> {
    let (name, value) = text
        .split_once('=')
        .ok_or_else(|| format!("{text:?}: expected NAME=VALUE"))?;
    let value: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("{text:?}: expected a number after '='"))?;
    if name.trim().is_empty() {
        return Err(format!("{text:?}: expected a parameter name before '='"));
    }
    Ok((name.trim().to_string(), value))
}

/// A log's `CHANNEL=COLUMN` (`--map` of `fit` and `compare`, the GUI's log options).
pub fn parse_map(text: &str) -> Result<(String, String), String> {
    match text.split_once('=') {
        Some((channel, column)) if !channel.trim().is_empty() && !column.trim().is_empty() => {
            Ok((channel.trim().to_string(), column.trim().to_string()))
        }
        _ => Err(format!("{text:?}: expected CHANNEL=COLUMN, such as q_elbow=pos_2")),
    }
}

/// The long help (`--help`) of `--set`, `--grid`, `--vary` and `--robust`: every parameter name
/// with its unit and rule, from the one table (`sim_core::fields`).
pub fn names_long_help() -> &'static str {
    static HELP: std::sync::LazyLock<String> = std::sync::LazyLock::new(sim_core::tuning::names_help);
    HELP.as_str()
}
