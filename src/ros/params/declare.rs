//! The machinery behind `NodeParams`' one declaration: the value kinds a parameter is parsed
//! with (type, range, what the docs say of it) and the `declare_params!` macro that turns the
//! table in `params.rs` into the struct, its `Default`, `set`, `values`, the topic-name list and
//! the docs' parameter table. Adding a parameter is one line of that table.
use anyhow::{bail, Result};
use ros2_client::ParameterValue;
use serde_yaml_ng::Value;

/// How one parameter's value is read from YAML (a params file or `-p name:=value`): the Rust
/// type it yields, the check of its range, and how the docs describe the accepted values.
pub trait Kind {
    /// The field's type.
    type Out;
    /// Reads `v` for the parameter `name`; the error names the parameter and what was expected.
    fn parse(&self, name: &str, v: &Value) -> Result<Self::Out>;
    /// The accepted values, as the docs' table writes them (`0..=1024`, `topic name`).
    fn accepts(&self) -> String;
    /// The value as a topic or action name the node resolves and remaps, `None` for other kinds.
    fn name_ref<'a>(&self, v: &'a Self::Out) -> Option<&'a String> {
        let _ = v;
        None
    }
    /// [`Kind::name_ref`], for resolving and remapping in place.
    fn name_mut<'a>(&self, v: &'a mut Self::Out) -> Option<&'a mut String> {
        let _ = v;
        None
    }
}

/// A field type as ROS 2's parameter services carry it (`ros2 param get`).
pub trait ToParameter {
    /// The value as a `rcl_interfaces/ParameterValue`.
    fn to_parameter(&self) -> ParameterValue;
}

impl ToParameter for bool {
    fn to_parameter(&self) -> ParameterValue {
        ParameterValue::Boolean(*self)
    }
}

impl ToParameter for i64 {
    fn to_parameter(&self) -> ParameterValue {
        ParameterValue::Integer(*self)
    }
}

impl ToParameter for f64 {
    fn to_parameter(&self) -> ParameterValue {
        ParameterValue::Double(*self)
    }
}

impl ToParameter for String {
    fn to_parameter(&self) -> ParameterValue {
        ParameterValue::String(self.clone())
    }
}

/// A parameter value as a params file writes it (`0.0`, `''`, `reliable`), for the docs.
pub fn yaml_text(v: &ParameterValue) -> String {
    match v {
        ParameterValue::Boolean(b) => b.to_string(),
        ParameterValue::Integer(i) => i.to_string(),
        ParameterValue::Double(d) => format!("{d:?}"),
        ParameterValue::String(s) if s.is_empty() => "''".into(),
        ParameterValue::String(s) => s.clone(),
        other => format!("{other:?}"),
    }
}

/// One declared parameter, for the docs' table and the params-file check.
#[derive(Debug, Clone, PartialEq)]
pub struct Declaration {
    /// The dotted name, as in params files (`gate.max_skate_ratio`).
    pub name: &'static str,
    /// The default, as a params file writes it.
    pub default: String,
    /// The accepted values ([`Kind::accepts`]).
    pub accepts: String,
    /// The field's doc comment, one line.
    pub doc: String,
}

/// Joins a field's `///` lines into one sentence for the docs' table.
pub fn one_line(doc: &[&str]) -> String {
    doc.iter()
        .map(|l| l.trim())
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

fn describe(v: &Value) -> String {
    serde_yaml_ng::to_string(v)
        .unwrap_or_default()
        .trim()
        .to_string()
}

fn string(name: &str, v: &Value) -> Result<String> {
    match v {
        Value::String(s) => Ok(s.clone()),
        other => bail!("parameter {name} must be a string, got {}", describe(other)),
    }
}

/// `true` or `false`.
pub struct Bool;

impl Kind for Bool {
    type Out = bool;
    fn parse(&self, name: &str, v: &Value) -> Result<bool> {
        match v {
            Value::Bool(b) => Ok(*b),
            other => bail!(
                "parameter {name} must be true or false, got {}",
                describe(other)
            ),
        }
    }
    fn accepts(&self) -> String {
        "`true`, `false`".into()
    }
}

/// An integer in `lo..=hi`.
pub struct Int(pub i64, pub i64);

impl Kind for Int {
    type Out = i64;
    fn parse(&self, name: &str, v: &Value) -> Result<i64> {
        let Int(lo, hi) = *self;
        let Some(i) = v.as_i64() else {
            bail!("parameter {name} must be an integer, got {}", describe(v))
        };
        anyhow::ensure!(
            (lo..=hi).contains(&i),
            "parameter {name} = {i} is out of range {lo}..={hi}"
        );
        Ok(i)
    }
    fn accepts(&self) -> String {
        format!("`{}..={}`", self.0, self.1)
    }
}

/// A finite number in `lo..=hi`.
pub struct Float(pub f64, pub f64);

impl Kind for Float {
    type Out = f64;
    fn parse(&self, name: &str, v: &Value) -> Result<f64> {
        let Float(lo, hi) = *self;
        let Some(f) = v.as_f64() else {
            bail!("parameter {name} must be a number, got {}", describe(v))
        };
        anyhow::ensure!(
            f.is_finite() && f >= lo && f <= hi,
            "parameter {name} = {f} is out of range {lo}..={hi}"
        );
        Ok(f)
    }
    fn accepts(&self) -> String {
        format!("`{}..={}`", short(self.0), short(self.1))
    }
}

/// A bound as the docs write it: an `f32` constant widened to `f64` (`MAX_DURATION_S`) printed
/// as the `f32` it was (`9.8`, not `9.800000190734863`).
fn short(x: f64) -> String {
    let narrow = x as f32;
    if narrow as f64 == x {
        narrow.to_string()
    } else {
        x.to_string()
    }
}

/// A rate in Hz: 0 (the motion's own rate) or positive, at most the given maximum.
pub struct Rate(pub f64);

impl Kind for Rate {
    type Out = f64;
    fn parse(&self, name: &str, v: &Value) -> Result<f64> {
        let Some(f) = v.as_f64() else {
            bail!("parameter {name} must be a number, got {}", describe(v))
        };
        anyhow::ensure!(
            f.is_finite() && (0.0..=self.0).contains(&f),
            "parameter {name} = {f} is out of range: a positive rate up to {} Hz, \
             or 0 for the motion's own {} fps",
            self.0,
            crate::motion::skeleton::T2M_FPS
        );
        Ok(f)
    }
    fn accepts(&self) -> String {
        format!("`0` or up to `{}` Hz", self.0)
    }
}

/// Any string (a path, or `''`).
pub struct Text;

impl Kind for Text {
    type Out = String;
    fn parse(&self, name: &str, v: &Value) -> Result<String> {
        string(name, v)
    }
    fn accepts(&self) -> String {
        "a string".into()
    }
}

/// A libtorch device: `auto`, `cpu`, `cuda`, `cuda:N` (`crate::device::DeviceSpec`).
pub struct Device;

impl Kind for Device {
    type Out = String;
    fn parse(&self, name: &str, v: &Value) -> Result<String> {
        let d = string(name, v)?;
        d.parse::<crate::device::DeviceSpec>()
            .map_err(|e| anyhow::anyhow!("parameter {name}: {e}"))?;
        Ok(d)
    }
    fn accepts(&self) -> String {
        "`auto`, `cpu`, `cuda`, `cuda:N`".into()
    }
}

/// A sampler name (`crate::diffusion::Sampler`), or `''` for the model's own.
pub struct SamplerName;

impl Kind for SamplerName {
    type Out = String;
    fn parse(&self, name: &str, v: &Value) -> Result<String> {
        let s = string(name, v)?;
        if !s.is_empty() {
            s.parse::<crate::diffusion::Sampler>()
                .map_err(|e| anyhow::anyhow!("parameter {name}: {e}"))?;
        }
        Ok(s)
    }
    fn accepts(&self) -> String {
        "`ancestral`, `ddim`, `dpmpp2m`, `''`".into()
    }
}

/// A frame id: not empty, no whitespace.
pub struct Frame;

impl Kind for Frame {
    type Out = String;
    fn parse(&self, name: &str, v: &Value) -> Result<String> {
        let s = string(name, v)?;
        anyhow::ensure!(
            !s.is_empty() && !s.contains(char::is_whitespace),
            "parameter {name}: bad frame id {s:?}"
        );
        Ok(s)
    }
    fn accepts(&self) -> String {
        "a frame id".into()
    }
}

/// A topic or action name: absolute, or relative (resolved under the namespace); private (`~`)
/// names are not supported. Every parameter of this kind is in `NodeParams::topics`.
pub struct Topic;

impl Kind for Topic {
    type Out = String;
    fn parse(&self, name: &str, v: &Value) -> Result<String> {
        let s = string(name, v)?;
        anyhow::ensure!(
            !s.starts_with('~'),
            "parameter {name}: private (~) topic names are not supported"
        );
        ros2_client::Name::parse(&s)
            .map_err(|e| anyhow::anyhow!("parameter {name}: bad topic name {s:?}: {e:?}"))?;
        Ok(s)
    }
    fn accepts(&self) -> String {
        "a topic name".into()
    }
    fn name_ref<'a>(&self, v: &'a String) -> Option<&'a String> {
        Some(v)
    }
    fn name_mut<'a>(&self, v: &'a mut String) -> Option<&'a mut String> {
        Some(v)
    }
}

/// One of a fixed set of words, each naming a value of `T`.
pub struct OneOf<T: 'static>(pub &'static [(&'static str, T)]);

impl<T: Copy + PartialEq + 'static> OneOf<T> {
    /// The word of `v` (the first one listed for it).
    pub fn word(&self, v: T) -> &'static str {
        self.0
            .iter()
            .find(|(_, t)| *t == v)
            .map(|(w, _)| *w)
            .unwrap_or("?")
    }
}

impl<T: Copy + 'static> Kind for OneOf<T> {
    type Out = T;
    fn parse(&self, name: &str, v: &Value) -> Result<T> {
        let s = string(name, v)?;
        match self.0.iter().find(|(w, _)| *w == s) {
            Some((_, t)) => Ok(*t),
            None => {
                let words: Vec<&str> = self.0.iter().map(|(w, _)| *w).collect();
                bail!("parameter {name}: {s:?} is not {}", words.join(" or "))
            }
        }
    }
    fn accepts(&self) -> String {
        let words: Vec<String> = self.0.iter().map(|(w, _)| format!("`{w}`")).collect();
        words.join(", ")
    }
}

/// Declares the node's parameters once: a struct whose fields are the plain parameters and one
/// nested struct per group (`gate: GateParams` holds `gate.*`), with `Default`, `set` (by dotted
/// name, parsing and range-checking with each field's [`Kind`]), `values` (every parameter for
/// ROS 2's parameter services), `declarations` (the docs' table) and the topic-name lists.
///
/// Each parameter is `/// doc` then `name: Type = default, Kind;`; the doc comment is the field's
/// rustdoc and the meaning column of docs/ros.md. `names` are fields that are not parameters (set
/// by `-r __node:=` / `-r __ns:=`).
macro_rules! declare_params {
    (
        $(#[doc = $sdoc:literal])*
        pub struct $name:ident {
            names {
                $( $(#[doc = $ndoc:literal])* $nf:ident : $nty:ty = $nd:expr; )*
            }
            params {
                $( $(#[doc = $pdoc:literal])* $pf:ident : $pty:ty = $pd:expr, $pk:expr; )*
            }
            groups {
                $(
                    $(#[doc = $gdoc:literal])*
                    $gf:ident : $gty:ident {
                        $( $(#[doc = $fdoc:literal])* $ff:ident : $fty:ty = $fd:expr, $fk:expr; )*
                    }
                )*
            }
        }
    ) => {
        $(#[doc = $sdoc])*
        #[derive(Debug, Clone, PartialEq)]
        pub struct $name {
            $( $(#[doc = $ndoc])* pub $nf: $nty, )*
            $( $(#[doc = $pdoc])* pub $pf: $pty, )*
            $( $(#[doc = $gdoc])* pub $gf: $gty, )*
        }

        $(
            $(#[doc = $gdoc])*
            #[derive(Debug, Clone, PartialEq)]
            pub struct $gty {
                $( $(#[doc = $fdoc])* pub $ff: $fty, )*
            }

            impl Default for $gty {
                fn default() -> Self {
                    $gty { $( $ff: From::from($fd), )* }
                }
            }
        )*

        impl Default for $name {
            fn default() -> Self {
                $name {
                    $( $nf: From::from($nd), )*
                    $( $pf: From::from($pd), )*
                    $( $gf: $gty::default(), )*
                }
            }
        }

        impl $name {
            /// Sets one parameter by its dotted name (`queue_size`, `gate.max_clip_m`), parsed
            /// and range-checked; an unknown name is an error naming it.
            pub fn set(&mut self, name: &str, v: &Value) -> Result<()> {
                use $crate::ros::params::declare::Kind as _;
                match name {
                    $( stringify!($pf) => self.$pf = $pk.parse(name, v)?, )*
                    $( $(
                        concat!(stringify!($gf), ".", stringify!($ff)) => {
                            self.$gf.$ff = $fk.parse(name, v)?
                        }
                    )* )*
                    other => bail!(
                        "unknown parameter {other:?} (see params/motion_node.yaml for the list)"
                    ),
                }
                Ok(())
            }

            /// Every parameter with its value, as the node declares them to ROS 2's parameter
            /// services (`ros2 param list/get`), names as in params files
            /// (`gate.max_skate_ratio`), in declaration order.
            pub fn values(&self) -> Vec<(&'static str, ros2_client::ParameterValue)> {
                use $crate::ros::params::declare::ToParameter as _;
                vec![
                    $( (stringify!($pf), self.$pf.to_parameter()), )*
                    $( $(
                        (
                            concat!(stringify!($gf), ".", stringify!($ff)),
                            self.$gf.$ff.to_parameter(),
                        ),
                    )* )*
                ]
            }

            /// Every parameter's name, default, accepted values and doc comment, in
            /// declaration order: the table of docs/ros.md.
            pub fn declarations() -> Vec<$crate::ros::params::declare::Declaration> {
                use $crate::ros::params::declare::{one_line, yaml_text, Declaration, Kind};
                let defaults = $name::default().values();
                let default_of = |n: &str| {
                    defaults
                        .iter()
                        .find(|(d, _)| *d == n)
                        .map(|(_, v)| yaml_text(v))
                        .unwrap_or_default()
                };
                vec![
                    $( Declaration {
                        name: stringify!($pf),
                        default: default_of(stringify!($pf)),
                        accepts: Kind::accepts(&$pk),
                        doc: one_line(&[$($pdoc),*]),
                    }, )*
                    $( $( Declaration {
                        name: concat!(stringify!($gf), ".", stringify!($ff)),
                        default: default_of(concat!(stringify!($gf), ".", stringify!($ff))),
                        accepts: Kind::accepts(&$fk),
                        doc: one_line(&[$($fdoc),*]),
                    }, )* )*
                ]
            }

            /// The topic and action names (every parameter of kind `Topic`), with their
            /// parameter names, in declaration order.
            pub fn topics(&self) -> Vec<(&'static str, &String)> {
                use $crate::ros::params::declare::Kind as _;
                let mut out = Vec::new();
                $( if let Some(t) = $pk.name_ref(&self.$pf) {
                    out.push((stringify!($pf), t));
                } )*
                $( $( if let Some(t) = $fk.name_ref(&self.$gf.$ff) {
                    out.push((concat!(stringify!($gf), ".", stringify!($ff)), t));
                } )* )*
                out
            }

            /// [`Self::topics`], to resolve and remap them in place.
            fn topics_mut(&mut self) -> Vec<(&'static str, &mut String)> {
                use $crate::ros::params::declare::Kind as _;
                let mut out = Vec::new();
                $( if let Some(t) = $pk.name_mut(&mut self.$pf) {
                    out.push((stringify!($pf), t));
                } )*
                $( $( if let Some(t) = $fk.name_mut(&mut self.$gf.$ff) {
                    out.push((concat!(stringify!($gf), ".", stringify!($ff)), t));
                } )* )*
                out
            }
        }
    };
}

pub(crate) use declare_params;
