//! Layered loading: embedded defaults, then an optional file, then an optional named profile
//! ([`crate::profile`]), then `--set KEY=VALUE` overrides, each layer replacing single keys of
//! the one below. Every leaf remembers which layer set it, so
//! an error names the file (or override) a bad value came from.

use std::collections::BTreeMap;
use std::path::Path;

use toml::{Table, Value};

use crate::error::ConfigError;
use crate::schema::BilboConfig;
use crate::validate::validate;

/// The default configuration, embedded in every binary.
pub const DEFAULT_TOML: &str = include_str!("../defaults/bilbo.toml");

const DEFAULTS_ORIGIN: &str = "embedded defaults";

/// A loaded, validated configuration and where each key came from.
#[derive(Debug, Clone)]
pub struct LoadedConfig {
    /// The configuration.
    pub config: BilboConfig,
    /// Dotted key path → origin (file path, `--set`, `embedded defaults`).
    pub origins: BTreeMap<String, String>,
}

impl LoadedConfig {
    /// The origin of `key`, or of its nearest parent that has one.
    pub fn origin_of(&self, key: &str) -> &str {
        origin_of(&self.origins, key)
    }
}

/// The embedded defaults alone.
pub fn defaults() -> Result<BilboConfig, ConfigError> {
    load(None, &[]).map(|l| l.config)
}

/// Loads defaults ← `file` ← `overrides` (each `a.b.c=value`, the value in TOML syntax; a bare
/// word is taken as a string), then type-checks and validates the result.
pub fn load(file: Option<&Path>, overrides: &[String]) -> Result<LoadedConfig, ConfigError> {
    load_with_profile(file, None, overrides)
}

/// Loads defaults ← `file` ← the profile called `profile` ← `overrides`, then type-checks and
/// validates the result ([`load`] without a profile).
///
/// # Errors
/// [`ConfigError::UnknownProfile`] for a name no profile has, and every error of [`load`].
pub fn load_with_profile(
    file: Option<&Path>,
    profile: Option<&str>,
    overrides: &[String],
) -> Result<LoadedConfig, ConfigError> {
    let profile = profile.map(crate::profile::profile).transpose()?;
    let mut merged = embedded_table(DEFAULT_TOML, DEFAULTS_ORIGIN)?;
    let mut origins = BTreeMap::new();
    record_origins(&merged, "", DEFAULTS_ORIGIN, &mut origins);

    if let Some(path) = file {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let table: Table = text.parse().map_err(|e: toml::de::Error| {
            let (line, column) = e
                .span()
                .map(|s| line_column(&text, s.start))
                .unwrap_or((0, 0));
            ConfigError::Syntax {
                path: path.to_path_buf(),
                line,
                column,
                message: e.message().to_string(),
            }
        })?;
        let origin = path.display().to_string();
        record_origins(&table, "", &origin, &mut origins);
        merge(&mut merged, table);
    }

    if let Some(profile) = profile {
        let origin = format!("profile {}", profile.name);
        let table = embedded_table(profile.toml, &origin)?;
        record_origins(&table, "", &origin, &mut origins);
        merge(&mut merged, table);
    }

    for text in overrides {
        let (key, value) = parse_override(text)?;
        set_path(&mut merged, &key, value).map_err(|reason| ConfigError::Override {
            text: text.clone(),
            reason,
        })?;
        origins.insert(key, format!("--set {text}"));
    }

    let config = typed(&merged, &origins)?;
    validate(&config).map_err(|v| ConfigError::Value {
        origin: origin_of(&origins, &v.key).to_string(),
        value: lookup(&merged, &v.key)
            .map(render)
            .unwrap_or_else(|| "(missing)".into()),
        key: v.key,
        expected: v.expected,
    })?;
    Ok(LoadedConfig { config, origins })
}

/// An embedded TOML text (the defaults, a profile) as a table. They are tested, so this fails
/// only in a corrupted binary; the error still names which text.
fn embedded_table(text: &str, origin: &str) -> Result<Table, ConfigError> {
    text.parse()
        .map_err(|e: toml::de::Error| ConfigError::Value {
            origin: origin.to_owned(),
            key: String::new(),
            value: String::new(),
            expected: format!("valid TOML ({e})"),
        })
}

fn typed(merged: &Table, origins: &BTreeMap<String, String>) -> Result<BilboConfig, ConfigError> {
    let value = Value::Table(merged.clone());
    serde_path_to_error::deserialize(value).map_err(|err| {
        let key = err.path().to_string();
        let inner = err.into_inner().to_string().trim().replace('\n', " ");
        let (key, value) = if let Some(field) = unknown_field(&inner) {
            let full = if key == "." || key.is_empty() {
                field.to_string()
            } else if key.ends_with(field) {
                key.clone()
            } else {
                format!("{key}.{field}")
            };
            (full, "(unknown key)".to_string())
        } else {
            let value = lookup(merged, &key)
                .map(render)
                .unwrap_or_else(|| "(missing)".into());
            (key, value)
        };
        ConfigError::Value {
            origin: origin_of(origins, &key).to_string(),
            key,
            value,
            expected: inner,
        }
    })
}

fn unknown_field(message: &str) -> Option<&str> {
    let rest = message.strip_prefix("unknown field `")?;
    rest.split('`').next()
}

fn origin_of<'a>(origins: &'a BTreeMap<String, String>, key: &str) -> &'a str {
    let mut k = key;
    loop {
        if let Some(o) = origins.get(k) {
            return o;
        }
        match k.rfind('.') {
            Some(i) => k = &k[..i],
            None => return DEFAULTS_ORIGIN,
        }
    }
}

fn record_origins(table: &Table, prefix: &str, origin: &str, out: &mut BTreeMap<String, String>) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Table(t) => {
                out.insert(key.clone(), origin.to_string());
                record_origins(t, &key, origin, out);
            }
            _ => {
                out.insert(key, origin.to_string());
            }
        }
    }
}

/// Deep merge: tables merge key by key, anything else replaces.
fn merge(base: &mut Table, over: Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(Value::Table(b)), Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

fn parse_override(text: &str) -> Result<(String, Value), ConfigError> {
    let bad = |reason: &str| ConfigError::Override {
        text: text.to_string(),
        reason: reason.to_string(),
    };
    let (key, raw) = text
        .split_once('=')
        .ok_or_else(|| bad("expected KEY=VALUE, e.g. planner.opt.kernels=100"))?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
        return Err(bad("the key must be a dotted path such as limits.margin"));
    }
    let raw = raw.trim();
    let value = match format!("v = {raw}").parse::<Table>() {
        Ok(mut t) => t.remove("v").ok_or_else(|| bad("no value"))?,
        Err(_) => Value::String(raw.to_string()),
    };
    Ok((key.to_string(), value))
}

fn set_path(table: &mut Table, key: &str, value: Value) -> Result<(), String> {
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts.pop().ok_or("empty key")?;
    let mut cur = table;
    let mut walked = String::new();
    for p in parts {
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(p);
        let entry = cur
            .entry(p.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        cur = match entry {
            Value::Table(t) => t,
            _ => return Err(format!("`{walked}` is a value, not a table")),
        };
    }
    cur.insert(last.to_string(), value);
    Ok(())
}

fn lookup<'a>(table: &'a Table, key: &str) -> Option<&'a Value> {
    let mut parts = key.split('.');
    let mut cur = table.get(parts.next()?)?;
    for p in parts {
        cur = cur.as_table()?.get(p)?;
    }
    Some(cur)
}

fn render(v: &Value) -> String {
    match v {
        Value::Table(_) => "(a table)".into(),
        other => other.to_string(),
    }
}

fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rfind('\n').map(|i| offset - i).unwrap_or(offset + 1);
    (line, column)
}
