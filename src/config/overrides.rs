//! `--set key=value` overrides and the positions and hints of parse errors.

use crate::error::InputError;

/// Apply `key=value` overrides (dotted keys) to a TOML value tree. The value
/// is parsed as TOML (so `0.1`, `true`, `"rk4"`, `[0,0,-9.81]` work); bare
/// words are taken as strings.
pub fn apply_overrides(value: &mut toml::Value, overrides: &[String]) -> Result<(), InputError> {
    for o in overrides {
        let (key, raw) = o.split_once('=').ok_or_else(|| {
            InputError::Other(format!(
                "--set `{o}`: expected key=value, e.g. flow.tau_star=0.09"
            ))
        })?;
        let key = key.trim();
        let raw = raw.trim();
        let parsed: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
            Ok(t) => t
                .get("v")
                .cloned()
                .unwrap_or(toml::Value::String(raw.into())),
            Err(_) => toml::Value::String(raw.into()),
        };
        // Giving one form of the shear stress replaces the other.
        let other = match key {
            "flow.tau0" => Some("tau_star"),
            "flow.tau_star" => Some("tau0"),
            _ => None,
        };
        if let Some(other) = other {
            if let Some(f) = value.get_mut("flow").and_then(|f| f.as_table_mut()) {
                f.remove(other);
            }
        }
        let parts: Vec<&str> = key.split('.').collect();
        let mut cur = &mut *value;
        for (i, part) in parts.iter().enumerate() {
            let tbl = cur.as_table_mut().ok_or_else(|| {
                InputError::key(key, format!("`{}` is not a table", parts[..i].join(".")))
            })?;
            if i + 1 == parts.len() {
                tbl.insert(part.to_string(), parsed.clone());
                break;
            }
            cur = tbl
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(Default::default()));
        }
    }
    Ok(())
}

/// " (at key `table.key`)" for an error position in a TOML text.
pub(super) fn locate_key(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    let Some(r) = span else { return String::new() };
    let start = r.start.min(text.len());
    let line_start = text[..start].rfind('\n').map(|i| i + 1).unwrap_or(0);
    let line = text[line_start..].lines().next().unwrap_or("");
    let table = text[..line_start]
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('['))
        .map(|l| l.trim().trim_matches(|c| c == '[' || c == ']').to_string());
    match line.split_once('=') {
        Some((k, _)) => {
            let k = k.trim();
            match table {
                Some(t) => format!(" (at key `{t}.{k}`)"),
                None => format!(" (at key `{k}`)"),
            }
        }
        None => match table {
            Some(t) => format!(" (in table `{t}`)"),
            None => String::new(),
        },
    }
}

pub(super) fn span_hint(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    match span {
        Some(r) => {
            let line = text[..r.start.min(text.len())].matches('\n').count() + 1;
            format!(" (line {line})")
        }
        None => String::new(),
    }
}

/// ", did you mean `x`?" when a close name exists.
pub fn nearest_hint(name: &str, candidates: &[&str]) -> String {
    candidates
        .iter()
        .map(|c| (strsim::levenshtein(name, c), *c))
        .min()
        .filter(|(d, _)| *d <= 3)
        .map(|(_, c)| format!(", did you mean `{c}`?"))
        .unwrap_or_default()
}

/// Refuse any key or table that the schema does not have, naming it with
/// its full dotted path and the nearest known name (a sibling first, else
/// the same name in another table: `time.d50` -> `particles.size.d50`).
pub(super) fn check_known_keys(value: &toml::Value, source_name: &str) -> Result<(), InputError> {
    check_table(value, "", source_name)
}

fn check_table(value: &toml::Value, prefix: &str, source_name: &str) -> Result<(), InputError> {
    let Some(t) = value.as_table() else {
        return Ok(());
    };
    let known = super::docs::KEY_DOCS;
    for (k, v) in t {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let Some(_) = known.iter().find(|(p, _)| *p == path) else {
            return Err(unknown_key(&path, k, prefix, v.is_table(), source_name));
        };
        if v.is_table() {
            check_table(v, &path, source_name)?;
        }
    }
    Ok(())
}

fn unknown_key(
    path: &str,
    leaf: &str,
    prefix: &str,
    is_table: bool,
    source_name: &str,
) -> InputError {
    let known = super::docs::KEY_DOCS;
    let depth = path.matches('.').count();
    // siblings: the known paths with the same parent
    let siblings: Vec<&str> = known
        .iter()
        .map(|(p, _)| *p)
        .filter(|p| p.matches('.').count() == depth)
        .filter(|p| match p.rsplit_once('.') {
            Some((parent, _)) => parent == prefix,
            None => prefix.is_empty(),
        })
        .collect();
    let mut hint = nearest_hint(path, &siblings);
    if is_table && !hint.is_empty() {
        // ", did you mean `flow`?" -> ", did you mean `[flow]`?"
        hint = hint.replacen('`', "`[", 1).replacen("`?", "]`?", 1);
    }
    if hint.is_empty() {
        let same_leaf: Vec<&str> = known
            .iter()
            .map(|(p, _)| *p)
            .filter(|p| p.rsplit('.').next() == Some(leaf))
            .collect();
        if let Some(p) = same_leaf.first() {
            hint = format!(", did you mean `{p}`?");
        }
    }
    let what = if is_table { "table" } else { "key" };
    let shown = if is_table {
        format!("[{path}]")
    } else {
        path.to_string()
    };
    let allowed = siblings
        .iter()
        .map(|p| p.rsplit('.').next().unwrap_or(p))
        .collect::<Vec<_>>()
        .join(", ");
    let inside = if prefix.is_empty() {
        "at the top level".to_string()
    } else {
        format!("in [{prefix}]")
    };
    InputError::Parse {
        source_name: source_name.into(),
        msg: format!("unknown {what} `{shown}`{hint} (known {inside}: {allowed})"),
    }
}
