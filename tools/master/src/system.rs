//! An SSP system loaded for co-simulation, as the harness's `Fmu` (tools/amfmu/fmu.py) loads
//! each component: its FMU imported with the `fmi` crate from the archive's `resources/`,
//! instantiated (named after the component, not visible, logging off), `fmi2SetupExperiment`
//! (the SSD's start time, no tolerance, no stop time), `fmi2EnterInitializationMode`, then its
//! parameter bindings set one by one in the SSD's order. The instances stay in initialization
//! mode; the master exchanges the initial values and exits it. Variables are known by name
//! from each FMU's modelDescription (value reference, type, causality, Real start value, the
//! outputs' direct dependencies), never hard-coded.

use crate::fmulog;
use crate::ssd::{SystemStructure, Value};
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{Common, InstanceCS};
use fmi::fmi2::schema::{Causality, ScalarVariableElement};
use fmi::fmi2::{Fmi2Error, Fmi2Res};
use fmi::traits::FmiImport;
use std::collections::HashMap;
use std::ffi::CString;
use std::io::{Cursor, Read};
use std::path::Path;
use std::rc::Rc;

/// The type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Real,
    Integer,
    Boolean,
    String,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Real => "Real",
            Kind::Integer => "Integer",
            Kind::Boolean => "Boolean",
            Kind::String => "String",
        }
    }
}

#[derive(Clone, Debug)]
pub struct Variable {
    pub vr: u32,
    pub kind: Kind,
    pub causality: Causality,
    /// A Real's start value.
    pub start: Option<f64>,
    /// For an output: the names of the variables it depends on directly (ModelStructure;
    /// `None`: on every input, the FMI 2.0 default when `dependencies` is absent or the
    /// output is not listed).
    pub depends_on: Option<Vec<String>>,
}

/// The status of an fmi2 call as the harness numbers and labels it (fmi2Status).
pub fn status(r: &Result<Fmi2Res, Fmi2Error>) -> u8 {
    match r {
        Ok(Fmi2Res::OK) => 0,
        Ok(Fmi2Res::Warning) => 1,
        Ok(Fmi2Res::Pending) => 5,
        Err(Fmi2Error::Discard) => 2,
        Err(Fmi2Error::Error) | Err(Fmi2Error::TypesPlatformMismatch(_)) => 3,
        Err(Fmi2Error::Fatal) => 4,
    }
}

pub const LABELS: [&str; 6] = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"];

fn fail<E: std::fmt::Display>(what: impl std::fmt::Display) -> impl FnOnce(E) -> String {
    move |e| format!("{what}: {e}")
}

/// The outputs' direct dependencies from `modelDescription.xml`'s ModelStructure (read here:
/// the schema crate does not tell an absent `dependencies` from an empty one): output name →
/// the names of the variables it depends on (`None`: on all).
fn output_dependencies(xml: &str) -> Result<HashMap<String, Option<Vec<String>>>, String> {
    let doc = roxmltree::Document::parse(xml).map_err(fail("modelDescription.xml"))?;
    let el = |n: &roxmltree::Node, name: &str| n.is_element() && n.tag_name().name() == name;
    let root = doc.root_element();
    let names: Vec<&str> = root
        .children()
        .filter(|n| el(n, "ModelVariables"))
        .flat_map(|n| n.children().filter(|c| el(c, "ScalarVariable")))
        .map(|v| v.attribute("name").unwrap_or(""))
        .collect();
    let name = |i: &str| -> Result<String, String> {
        let k: usize = i.parse().map_err(|_| format!("modelDescription.xml: ModelStructure index '{i}' is not a number"))?;
        names
            .get(k.wrapping_sub(1))
            .map(|s| s.to_string())
            .ok_or_else(|| format!("modelDescription.xml: ModelStructure index {k} out of range"))
    };
    let mut out = HashMap::new();
    for u in root
        .children()
        .filter(|n| el(n, "ModelStructure"))
        .flat_map(|n| n.children().filter(|c| el(c, "Outputs")))
        .flat_map(|n| n.children().filter(|c| el(c, "Unknown")))
    {
        let output = name(u.attribute("index").unwrap_or(""))?;
        let deps = match u.attribute("dependencies") {
            None => None,
            Some(d) => Some(d.split_whitespace().map(name).collect::<Result<Vec<_>, _>>()?),
        };
        out.insert(output, deps);
    }
    Ok(out)
}

/// What an FMU import gives every instance of it: the import (which owns the unpacked FMU),
/// its loaded library, its variables and their dependencies.
struct Imported {
    /// A handle on the FMU's shared library for as long as the import lives. Every instance
    /// opens the library again (the `fmi` crate's binding); without this handle the last
    /// instance's end would unload it, and the next run would map, relocate and initialize it
    /// anew (~0.5–1 ms per FMU and run). Declared before `import`: closed before its folder
    /// is removed.
    _library: <Fmi2Import as FmiImport>::Binding,
    import: Fmi2Import,
    model_identifier: String,
    variables: HashMap<String, Variable>,
    order: Vec<String>,
}

/// FMUs imported once and instantiated again for every system loaded with the cache (the
/// `serve` command's runs): keyed by the FMU archive's bytes, compared whole (so a rebuilt
/// FMU is imported anew under the same name), at most [`ImportCache::CAPACITY`] imports (the
/// oldest is dropped, its folder removed, once no instance uses it).
#[derive(Default)]
pub struct ImportCache {
    entries: Vec<(Vec<u8>, Rc<Imported>)>,
}

impl ImportCache {
    pub const CAPACITY: usize = 8;

    pub fn new() -> Self {
        Self::default()
    }

    /// How many imports it holds.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The shared libraries of the imports it holds (each loaded for as long as it is held).
    pub fn libraries(&self) -> Vec<std::path::PathBuf> {
        self.entries
            .iter()
            .filter_map(|(_, i)| Some(i.import.archive_path().join(i.import.shared_lib_path(&i.model_identifier).ok()?)))
            .collect()
    }

    fn get(&mut self, file: &str, fmu: Vec<u8>) -> Result<Rc<Imported>, String> {
        if let Some((_, i)) = self.entries.iter().find(|(bytes, _)| *bytes == fmu) {
            return Ok(i.clone());
        }
        let imported = Rc::new(Imported::new(file, fmu.clone())?);
        if self.entries.len() >= Self::CAPACITY {
            self.entries.remove(0);
        }
        self.entries.push((fmu, imported.clone()));
        Ok(imported)
    }
}

impl Imported {
    fn new(file: &str, fmu: Vec<u8>) -> Result<Imported, String> {
        let md_xml = {
            let mut zip = zip::ZipArchive::new(Cursor::new(&fmu)).map_err(|e| format!("{file}: not an FMU (not a zip file: {e})"))?;
            let mut xml = String::new();
            zip.by_name("modelDescription.xml")
                .map_err(|_| format!("{file}: no modelDescription.xml"))?
                .read_to_string(&mut xml)
                .map_err(fail(format!("{file}: modelDescription.xml")))?;
            xml
        };
        let mut deps = output_dependencies(&md_xml).map_err(fail(file))?;
        let import: Fmi2Import = fmi::import::new(Cursor::new(fmu)).map_err(fail(file))?;
        let md = import.model_description();
        let cs = md.co_simulation.as_ref().ok_or(format!("{file}: not a co-simulation FMU"))?;
        let model_identifier = cs.model_identifier.clone();
        let mut variables = HashMap::new();
        let mut order = Vec::new();
        for v in &md.model_variables.variables {
            let (kind, start) = match &v.elem {
                ScalarVariableElement::Real(r) => (Kind::Real, r.start),
                ScalarVariableElement::Integer(_) | ScalarVariableElement::Enumeration => (Kind::Integer, None),
                ScalarVariableElement::Boolean(_) => (Kind::Boolean, None),
                ScalarVariableElement::String => (Kind::String, None),
            };
            let depends_on = deps.remove(&v.name).unwrap_or(None);
            variables.insert(v.name.clone(), Variable { vr: v.value_reference, kind, causality: v.causality.clone(), start, depends_on });
            order.push(v.name.clone());
        }
        let library = import.binding(&model_identifier).map_err(fail(format!("{file}: loading its library")))?;
        Ok(Imported { _library: library, import, model_identifier, variables, order })
    }
}

/// One component: its instance and its import (which owns the unpacked FMU; dropped after
/// the instance), its variables, and what it logged.
pub struct Component {
    pub name: String,
    /// The FMU's file name (`AerialManipulatorPlant.fmu`): how messages name it.
    pub fmu: String,
    pub model_identifier: String,
    pub variables: HashMap<String, Variable>,
    /// Variable names in modelDescription order.
    pub order: Vec<String>,
    pub instance: InstanceCS,
    _import: Rc<Imported>,
    /// (status, message) of every warning and error it logged.
    pub log: Vec<(u8, String)>,
}

impl Component {
    fn load(name: &str, source: &str, fmu: Vec<u8>, cache: &mut ImportCache) -> Result<Component, String> {
        let file = source.rsplit('/').next().unwrap_or(source).to_string();
        let imported = cache.get(&file, fmu)?;
        let instance = match imported.import.instantiate_cs(name, false, false) {
            Ok(i) => i,
            Err(_) => {
                let logged = fmulog::take();
                let last = logged.iter().rev().find(|m| m.instance == name && m.status >= fmulog::ERROR);
                return Err(format!("{file}: fmi2Instantiate failed: {}", last.map_or("(no message)", |m| m.text.as_str())));
            }
        };
        Ok(Component {
            name: name.to_string(),
            fmu: file,
            model_identifier: imported.model_identifier.clone(),
            variables: imported.variables.clone(),
            order: imported.order.clone(),
            instance,
            _import: imported,
            log: Vec::new(),
        })
    }

    /// The variable `name`, or an error naming the FMU.
    pub fn variable(&self, name: &str) -> Result<&Variable, String> {
        self.variables.get(name).ok_or_else(|| format!("{} has no variable '{name}'", self.fmu))
    }

    /// Value references of variables of type `kind`, by name.
    pub fn vrs(&self, names: &[String], kind: Kind) -> Result<Vec<u32>, String> {
        names
            .iter()
            .map(|n| {
                let v = self.variable(n)?;
                if v.kind != kind {
                    return Err(format!("{}: '{n}' is a {}, not a {}", self.fmu, v.kind.name(), kind.name()));
                }
                Ok(v.vr)
            })
            .collect()
    }

    /// The last error it logged ("(no message)" when none), as the harness's `last_error`.
    pub fn last_error(&self) -> String {
        self.log.iter().rev().find(|(s, _)| *s >= fmulog::ERROR).map(|(_, m)| m.clone()).unwrap_or_else(|| "(no message)".into())
    }

    /// Its warnings, in order.
    pub fn warnings(&self) -> Vec<String> {
        self.log.iter().filter(|(s, _)| *s == fmulog::WARNING).map(|(_, m)| m.clone()).collect()
    }

    fn set_parameter(&mut self, name: &str, value: &Value) -> Result<Result<Fmi2Res, Fmi2Error>, String> {
        let v = self.variable(name)?.clone();
        let what = || format!("{}: cannot set '{name}' = {value}", self.fmu);
        let i = &mut self.instance;
        Ok(match (v.kind, value) {
            (Kind::Real, Value::Real(x)) => i.set_real(&[v.vr], &[*x]),
            (Kind::Real, Value::Integer(x)) => i.set_real(&[v.vr], &[*x as f64]),
            (Kind::Integer, Value::Integer(x)) => i.set_integer(&[v.vr], &[*x]),
            (Kind::Boolean, Value::Boolean(x)) => i.set_boolean(&[v.vr], &[*x as i32]),
            (Kind::String, Value::String(x)) => {
                let s = CString::new(x.as_str()).map_err(|e| format!("{}: {e}", what()))?;
                i.set_string(&[v.vr], &[s]).map(|_| Fmi2Res::OK)
            }
            (k, _) => return Err(format!("{}: not a value for a {} variable", what(), k.name())),
        })
    }
}

pub struct System {
    pub structure: SystemStructure,
    pub components: Vec<Component>,
    /// Messages of instances that are not (or no longer) components.
    pub stray_log: Vec<fmulog::Message>,
}

impl System {
    /// Loads the SSP archive `ssp` (see the module's description).
    pub fn load(ssp: &Path) -> Result<System, String> {
        Self::load_cached(ssp, &mut ImportCache::new())
    }

    /// [`System::load`] with the FMUs imported through `cache` (once for every FMU the
    /// cache has seen): what another run of a system of the same FMUs needs.
    pub fn load_cached(ssp: &Path, cache: &mut ImportCache) -> Result<System, String> {
        fmulog::install();
        let _ = fmulog::take(); // whatever an earlier system on this thread left
        let structure = SystemStructure::read(ssp)?;
        let shown = ssp.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| ssp.display().to_string());
        let f = std::fs::File::open(ssp).map_err(fail(ssp.display()))?;
        let mut zip = zip::ZipArchive::new(f).map_err(fail(ssp.display()))?;
        let mut system = System { structure: structure.clone(), components: Vec::new(), stray_log: Vec::new() };
        for c in &structure.components {
            let mut bytes = Vec::new();
            zip.by_name(&c.source)
                .map_err(|_| format!("{shown}: component '{}': no {} in the archive", c.name, c.source))?
                .read_to_end(&mut bytes)
                .map_err(fail(&c.source))?;
            let comp = Component::load(&c.name, &c.source, bytes, cache)?;
            system.components.push(comp);
            system.collect_log();
            system.prepare(system.components.len() - 1)?;
        }
        system.collect_log();
        Ok(system)
    }

    /// fmi2SetupExperiment, fmi2EnterInitializationMode and the parameters of component `k`.
    fn prepare(&mut self, k: usize) -> Result<(), String> {
        let start = self.structure.start_time;
        let r = self.components[k].instance.setup_experiment(None, start, None);
        self.check_init(k, r, "fmi2SetupExperiment")?;
        let r = self.components[k].instance.enter_initialization_mode();
        self.check_init(k, r, "fmi2EnterInitializationMode")?;
        let params = self.structure.components[k].parameters.clone();
        for (name, value) in &params {
            let r = self.components[k].set_parameter(name, value)?;
            if status(&r) >= 2 {
                self.collect_log();
                let comp = &self.components[k];
                return Err(format!("{}: cannot set '{name}' = {value}: {}", comp.fmu, comp.last_error()));
            }
        }
        Ok(())
    }

    /// Brings every instance back to where `load` left it (fmi2Reset, then as loaded), for
    /// another run without unpacking and loading the FMUs again (benchmarks).
    pub fn reset(&mut self) -> Result<(), String> {
        for k in 0..self.components.len() {
            let r = self.components[k].instance.reset();
            self.check_init(k, r, "fmi2Reset")?;
            self.collect_log();
            self.components[k].log.clear();
            self.prepare(k)?;
        }
        Ok(())
    }

    fn check_init(&mut self, k: usize, r: Result<Fmi2Res, Fmi2Error>, what: &str) -> Result<(), String> {
        if status(&r) >= 2 {
            self.collect_log();
            let c = &self.components[k];
            return Err(format!("{}: {what} failed: {}", c.fmu, c.last_error()));
        }
        Ok(())
    }

    /// Moves the messages logged on this thread into their components' logs.
    pub fn collect_log(&mut self) {
        if !fmulog::pending() {
            return;
        }
        for m in fmulog::take() {
            match self.components.iter_mut().find(|c| c.name == m.instance) {
                Some(c) => c.log.push((m.status, m.text)),
                None => self.stray_log.push(m),
            }
        }
    }

    pub fn index(&self, name: &str) -> Result<usize, String> {
        self.components.iter().position(|c| c.name == name).ok_or_else(|| {
            let names: Vec<&str> = self.components.iter().map(|c| c.name.as_str()).collect();
            format!("the system has no component '{name}' (components: {})", names.join(", "))
        })
    }
}

impl Drop for System {
    fn drop(&mut self) {
        // as the harness closes an FMU: fmi2Terminate (whatever it returns), then the
        // instance is freed (the fmi crate's Drop) before its import's folder is removed
        for c in &mut self.components {
            let _ = c.instance.terminate();
        }
        let _ = fmulog::take();
    }
}
