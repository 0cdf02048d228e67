//! One declaration per parameter.
//!
//! Every preset field is declared once, with the [`params!`] macro: its doc (the rustdoc, the
//! editor's tooltip and the README's meaning), its type, its default, and a [`Spec`] with its
//! valid range, unit and widget. From that one declaration come the struct, its `Default`, the
//! range checks of [`Preset::validate`](crate::Preset::validate), the editor's widgets (through
//! a [`Visitor`]), the README's parameter table ([`parameter_table`]) and the inventory test.
//!
//! Checks that relate two fields (a camera's far plane beyond its near plane, a domain's
//! `max` above its `min`) and list items (lights, primitives, models) are written by hand in
//! the group's `validate`.

use crate::error::{check_f32, check_u32, Error, Result};
use std::fmt::Debug;

/// How an editor shows a parameter. `Auto` picks by type and range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Widget {
    /// By type: a slider for numbers (logarithmic over wide positive ranges), a checkbox for
    /// flags, drag values for vectors.
    Auto,
    /// A linear-RGB color in [0, 1].
    Color,
    /// A linear HDR radiance: a hue and a scale.
    Radiance,
    /// A direction (normalized on use).
    Direction,
    /// A number typed or dragged, without a slider (seeds, wide ranges).
    Drag,
}

/// The declared range, unit and widget of a parameter (see [`range`], [`flag`], [`other`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spec {
    /// Smallest valid value (each component of a vector).
    pub min: f64,
    /// Largest valid value (each component of a vector).
    pub max: f64,
    /// Unit, as written after a value (`"m"`, `"1/m"`, `"m/s"`; empty when dimensionless).
    pub unit: &'static str,
    /// Editor widget.
    pub widget: Widget,
    /// Drag speed of a drag widget per pixel (0: chosen from the range).
    pub step: f64,
    /// Valid values, in words, of a parameter without a numeric range (`other`).
    pub values: &'static str,
    /// A sub-heading in the editor (e.g. `"Noise"`); `None` for the group's main list.
    pub section: Option<&'static str>,
}

/// A number (or each component of a vector) valid in `[min, max]`.
pub const fn range(min: f64, max: f64) -> Spec {
    Spec { min, max, unit: "", widget: Widget::Auto, step: 0.0, values: "", section: None }
}

/// A boolean flag.
pub const fn flag() -> Spec {
    Spec { values: "bool", ..range(0.0, 1.0) }
}

/// A nested group of parameters, declared with [`params!`] itself.
pub const fn group() -> Spec {
    Spec { values: "group", ..range(0.0, 0.0) }
}

/// A parameter without a numeric range (a choice, a path, a list); `values` says what is
/// valid, and the group's `validate` checks it by hand.
pub const fn other(values: &'static str) -> Spec {
    Spec { values, ..range(0.0, 0.0) }
}

impl Spec {
    /// With a unit.
    pub const fn unit(self, unit: &'static str) -> Self {
        Self { unit, ..self }
    }
    /// With a widget.
    pub const fn widget(self, widget: Widget) -> Self {
        Self { widget, ..self }
    }
    /// With a drag speed.
    pub const fn step(self, step: f64) -> Self {
        Self { step, ..self }
    }
    /// Under an editor sub-heading.
    pub const fn section(self, section: &'static str) -> Self {
        Self { section: Some(section), ..self }
    }
    /// True for a numeric range (not a flag, group or other).
    pub const fn is_numeric(&self) -> bool {
        self.values.is_empty()
    }
}

/// One declared parameter: its field name, its doc and its [`Spec`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Param {
    /// The field's name.
    pub name: &'static str,
    /// The field's doc comment (one line per doc line).
    pub doc: &'static str,
    /// Range, unit, widget.
    pub spec: Spec,
}

impl Param {
    /// The doc comment as one paragraph.
    pub fn doc_line(&self) -> String {
        self.doc.split('\n').map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join(" ")
    }
}

/// A parameter met while visiting: its dotted path in the preset (`density.coverage`) and its
/// declaration.
#[derive(Clone, Copy, Debug)]
pub struct Field<'a> {
    /// Dotted path from the preset's root (or from the visited group).
    pub path: &'a str,
    /// The declaration.
    pub param: &'static Param,
}

/// Walks the parameters of a group, in declaration order. Every method does nothing by
/// default; [`enter`](Self::enter) decides whether a nested group is walked.
#[allow(unused_variables)]
pub trait Visitor {
    /// A float.
    fn f32(&mut self, field: Field, value: &mut f32) {}
    /// An integer.
    fn u32(&mut self, field: Field, value: &mut u32) {}
    /// A flag.
    fn bool(&mut self, field: Field, value: &mut bool) {}
    /// A float vector (position, color, direction).
    fn vec3(&mut self, field: Field, value: &mut [f32; 3]) {}
    /// An integer vector.
    fn uvec3(&mut self, field: Field, value: &mut [u32; 3]) {}
    /// A parameter without a numeric range (choice, path, list); shown by hand.
    fn other(&mut self, field: Field, value: &dyn Debug) {}
    /// A nested group: return false to skip it. `leave` follows a walked group.
    fn enter(&mut self, field: Field) -> bool {
        true
    }
    /// The end of a nested group.
    fn leave(&mut self, field: Field) {}
}

/// A group of parameters declared with [`params!`].
pub trait Params {
    /// Visits every parameter in declaration order; `prefix` is the group's dotted path
    /// (empty at the root).
    fn visit(&mut self, prefix: &str, visitor: &mut dyn Visitor);
}

/// A value a [`Visitor`] can be shown: implemented for the field types of the presets.
pub trait Value {
    /// Calls the visitor's method for this type.
    fn accept(&mut self, field: Field, visitor: &mut dyn Visitor);
}

impl Value for f32 {
    fn accept(&mut self, field: Field, visitor: &mut dyn Visitor) {
        visitor.f32(field, self)
    }
}
impl Value for u32 {
    fn accept(&mut self, field: Field, visitor: &mut dyn Visitor) {
        visitor.u32(field, self)
    }
}
impl Value for bool {
    fn accept(&mut self, field: Field, visitor: &mut dyn Visitor) {
        visitor.bool(field, self)
    }
}
impl Value for [f32; 3] {
    fn accept(&mut self, field: Field, visitor: &mut dyn Visitor) {
        visitor.vec3(field, self)
    }
}
impl Value for [u32; 3] {
    fn accept(&mut self, field: Field, visitor: &mut dyn Visitor) {
        visitor.uvec3(field, self)
    }
}
impl<T: Debug> Value for Option<T> {
    fn accept(&mut self, field: Field, visitor: &mut dyn Visitor) {
        visitor.other(field, self)
    }
}
impl<T: Debug> Value for Vec<T> {
    fn accept(&mut self, field: Field, visitor: &mut dyn Visitor) {
        visitor.other(field, self)
    }
}

/// `prefix.name`, or `name` at the root.
pub fn join(prefix: &str, name: &str) -> String {
    if prefix.is_empty() {
        name.to_string()
    } else {
        format!("{prefix}.{name}")
    }
}

/// Declares a group of parameters: the struct (serde, missing fields default, unknown fields
/// rejected), its `Default`, its `PARAMS` table and its [`Params`] and [`Value`] impls. Each
/// field reads `/// doc` `pub name: Type = default, spec;`.
#[macro_export]
#[doc(hidden)]
macro_rules! params {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $(
                $(#[doc = $doc:literal])*
                pub $field:ident : $ty:ty = $default:expr, $spec:expr;
            )*
        }
    ) => {
        $(#[$meta])*
        #[serde(deny_unknown_fields, default)]
        pub struct $name {
            $( $(#[doc = $doc])* pub $field: $ty, )*
        }

        impl Default for $name {
            fn default() -> Self {
                Self { $( $field: $default, )* }
            }
        }

        impl $name {
            /// The declaration of every field, in order.
            pub const PARAMS: &'static [$crate::param::Param] = &[
                $( $crate::param::Param {
                    name: stringify!($field),
                    doc: concat!($( $doc, "\n", )*),
                    spec: $spec,
                }, )*
            ];
        }

        impl $crate::param::Params for $name {
            fn visit(&mut self, prefix: &str, visitor: &mut dyn $crate::param::Visitor) {
                let mut params = Self::PARAMS.iter();
                $(
                    if let Some(param) = params.next() {
                        let path = $crate::param::join(prefix, stringify!($field));
                        let field = $crate::param::Field { path: &path, param };
                        $crate::param::Value::accept(&mut self.$field, field, visitor);
                    }
                )*
            }
        }

        impl $crate::param::Value for $name {
            fn accept(&mut self, field: $crate::param::Field, visitor: &mut dyn $crate::param::Visitor) {
                if visitor.enter(field) {
                    $crate::param::Params::visit(self, field.path, visitor);
                    visitor.leave(field);
                }
            }
        }
    };
}
pub use params;

/// Implements [`Value`] as [`Visitor::other`] for a choice enum.
macro_rules! other_value {
    ($($ty:ty),* $(,)?) => {
        $(impl $crate::param::Value for $ty {
            fn accept(&mut self, field: $crate::param::Field, visitor: &mut dyn $crate::param::Visitor) {
                visitor.other(field, self)
            }
        })*
    };
}
pub(crate) use other_value;

/// Checks every numeric parameter of a group, its nested groups included, against its declared
/// range, in declaration order; the error names the first bad field by its dotted path.
pub fn check<P: Params + Clone>(group: &P, prefix: &str) -> Result<()> {
    struct Checker(Result<()>);
    impl Checker {
        fn run(&mut self, f: impl FnOnce() -> Result<()>) {
            if self.0.is_ok() {
                self.0 = f();
            }
        }
    }
    impl Visitor for Checker {
        fn f32(&mut self, field: Field, value: &mut f32) {
            let s = field.param.spec;
            self.run(|| check_f32(field.path, *value, s.min as f32, s.max as f32));
        }
        fn u32(&mut self, field: Field, value: &mut u32) {
            let s = field.param.spec;
            self.run(|| check_u32(field.path, *value, s.min as u32, s.max as u32));
        }
        fn vec3(&mut self, field: Field, value: &mut [f32; 3]) {
            let s = field.param.spec;
            for (i, v) in value.iter().enumerate() {
                self.run(|| check_f32(&format!("{}[{i}]", field.path), *v, s.min as f32, s.max as f32));
            }
        }
        fn uvec3(&mut self, field: Field, value: &mut [u32; 3]) {
            let s = field.param.spec;
            for (i, v) in value.iter().enumerate() {
                self.run(|| check_u32(&format!("{}[{i}]", field.path), *v, s.min as u32, s.max as u32));
            }
        }
        fn enter(&mut self, _: Field) -> bool {
            // Nested groups are checked in declaration order, as fields of this group.
            true
        }
    }
    let mut checker = Checker(Ok(()));
    group.clone().visit(prefix, &mut checker);
    checker.0
}

/// An [`Error::InvalidParameter`] for a hand-written check.
pub fn invalid(field: impl Into<String>, value: impl Into<String>, expected: impl Into<String>) -> Error {
    Error::InvalidParameter { field: field.into(), value: value.into(), expected: expected.into() }
}

/// A number as the README writes it: `1e6` for large powers of ten, no trailing `.0`.
pub fn format_number(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if a >= 1.0e5 && (a.log10().fract() == 0.0) {
        return format!("{}1e{}", if v < 0.0 { "−" } else { "" }, a.log10() as i32);
    }
    let s = if v.fract() == 0.0 && a < 9.0e15 { format!("{}", v as i64) } else { format!("{}", v as f32) };
    s.replace('-', "−")
}

/// Rustdoc's intra-doc links (`` [`a`](crate::b) `` and `` [`a`] ``) as plain code spans.
fn strip_links(doc: &str) -> String {
    let mut out = String::with_capacity(doc.len());
    let mut rest = doc;
    while let Some(i) = rest.find("[`") {
        out.push_str(&rest[..i]);
        let after = &rest[i + 1..];
        match after.find("`]") {
            Some(j) => {
                out.push_str(&after[..j + 1]);
                rest = &after[j + 2..];
                if rest.starts_with('(') {
                    rest = rest.find(')').map_or(rest, |k| &rest[k + 1..]);
                }
            }
            None => {
                out.push('[');
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out
}

/// Every declared parameter of the preset as a markdown table (path, default, range, unit,
/// meaning): the README's parameter section, generated.
pub fn parameter_table() -> String {
    struct Table(Vec<String>);
    fn row(t: &mut Table, field: Field, default: String) {
        let s = field.param.spec;
        let range = if s.is_numeric() {
            if s.min == s.max {
                format_number(s.min)
            } else {
                format!("{} – {}", format_number(s.min), format_number(s.max))
            }
        } else {
            s.values.to_string()
        };
        let unit = if s.unit.is_empty() { String::new() } else { format!("`{}`", s.unit) };
        let doc = strip_links(&field.param.doc_line()).replace('|', "\\|");
        t.0.push(format!("| `{}` | {} | {} | {} | {} |", field.path, default, range, unit, doc));
    }
    fn vec(v: impl Iterator<Item = String>) -> String {
        format!("({})", v.collect::<Vec<_>>().join(", "))
    }
    impl Visitor for Table {
        fn f32(&mut self, field: Field, value: &mut f32) {
            row(self, field, format_number(*value as f64))
        }
        fn u32(&mut self, field: Field, value: &mut u32) {
            row(self, field, value.to_string())
        }
        fn bool(&mut self, field: Field, value: &mut bool) {
            row(self, field, value.to_string())
        }
        fn vec3(&mut self, field: Field, value: &mut [f32; 3]) {
            row(self, field, vec(value.iter().map(|v| format_number(*v as f64))))
        }
        fn uvec3(&mut self, field: Field, value: &mut [u32; 3]) {
            row(self, field, vec(value.iter().map(u32::to_string)))
        }
        fn other(&mut self, field: Field, value: &dyn Debug) {
            let text = format!("{value:?}");
            let text = if text.len() > 40 { "see meaning".to_string() } else { format!("`{text}`") };
            row(self, field, text)
        }
    }
    let mut table = Table(vec!["| Field | Default | Range | Unit | Meaning |".into(), "|---|---|---|---|---|".into()]);
    crate::Preset::default().visit("", &mut table);
    // Groups that are `None` by default (the terrain) are listed from their own defaults.
    crate::TerrainParams::default().visit("scene.terrain", &mut table);
    // Each layer of the list (the defaults: the first default layer, a cumulus).
    crate::Layer::default().visit("layer.layers[i]", &mut table);
    table.0.join("\n") + "\n"
}
