//! The parts of an SSP 1.0 `SystemStructure.ssd` a fixed-step master needs, as the harness's
//! reader (`tools/amfmu/ssp.py`, `read_system`) takes them: a flat system of FMU components
//! with their connectors and parameter bindings (inline `ssv:ParameterSet`s, or `.ssv` files
//! in the archive, with an optional `prefix`), the connections between components (with an
//! optional `ssc:LinearTransformation`), the default experiment and the communication step
//! (OSP's `FixedStepAlgorithm` annotation, as the project's SSP writer puts it: SSP 1.0 has
//! no element for it). Anything else a master would have to interpret (nested systems,
//! signal dictionaries, non-FMU components, connections to system connectors, other
//! transformations, parameter mappings) is refused with an error that names it.

use std::io::Read;
use std::path::Path;

pub const SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
pub const SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
pub const SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
pub const OSP: &str = "http://opensimulationplatform.com/SSP/OSPAnnotations";
const FMU_TYPE: &str = "application/x-fmu-sharedlibrary";

/// A parameter value as an SSV parameter set types it.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Real(x) => write!(f, "{x:?}"),
            Value::Integer(x) => write!(f, "{x}"),
            Value::Boolean(x) => write!(f, "{}", if *x { "True" } else { "False" }),
            Value::String(x) => write!(f, "'{x}'"),
        }
    }
}

/// A connector of a component (`kind`: "input", "output", "parameter", ...).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Connector {
    pub name: String,
    pub kind: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Component {
    pub name: String,
    /// The FMU inside the archive (`resources/<model>.fmu`, without a leading `./`).
    pub source: String,
    pub connectors: Vec<Connector>,
    /// Parameter name → value, in the order the harness sets them (document order; a later
    /// binding of the same name replaces the value in place, like a Python dict update).
    pub parameters: Vec<(String, Value)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Connection {
    pub start_element: String,
    pub start_connector: String,
    pub end_element: String,
    pub end_connector: String,
    /// `ssc:LinearTransformation`: end = factor · start + offset (1 and 0 without one).
    pub factor: f64,
    pub offset: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SystemStructure {
    /// The root's `name` (the scenario's name in the project's files).
    pub name: String,
    pub components: Vec<Component>,
    pub connections: Vec<Connection>,
    pub start_time: f64,
    pub stop_time: f64,
    /// The communication step, s.
    pub step: f64,
}

type Node<'a, 'i> = roxmltree::Node<'a, 'i>;

fn describe(n: Node) -> String {
    match n.attribute("name") {
        Some(name) => format!("<{} name=\"{name}\">", n.tag_name().name()),
        None => format!("<{}>", n.tag_name().name()),
    }
}

fn attr<'a>(n: Node<'a, '_>, name: &str) -> Result<&'a str, String> {
    n.attribute(name).ok_or_else(|| format!("{} has no attribute '{name}'", describe(n)))
}

fn number(n: Node, name: &str) -> Result<f64, String> {
    let s = attr(n, name)?;
    let x: f64 = s.trim().parse().map_err(|_| format!("{} {name}=\"{s}\" is not a number", describe(n)))?;
    if !x.is_finite() {
        return Err(format!("{} {name}=\"{s}\" is not finite", describe(n)));
    }
    Ok(x)
}

fn is(n: &Node, ns: &str, name: &str) -> bool {
    n.is_element() && n.tag_name().namespace() == Some(ns) && n.tag_name().name() == name
}

fn elements<'a, 'i>(n: Node<'a, 'i>) -> impl Iterator<Item = Node<'a, 'i>> {
    n.children().filter(|c| c.is_element())
}

fn children<'a, 'i>(n: Node<'a, 'i>, ns: &'static str, name: &'static str) -> impl Iterator<Item = Node<'a, 'i>> {
    n.children().filter(move |c| is(c, ns, name))
}

fn parameter(p: Node, where_: &str) -> Result<(String, Value), String> {
    let name = attr(p, "name")?.to_string();
    let typed: Vec<Node> = elements(p).collect();
    if typed.len() != 1 {
        return Err(format!("{where_}: parameter '{name}' has {} value elements", typed.len()));
    }
    let typed = typed[0];
    let kind = typed.tag_name().name();
    let text = attr(typed, "value").map_err(|e| format!("{where_}: parameter '{name}': {e}"))?;
    let bad = || format!("{where_}: parameter '{name}': value \"{text}\" is not a valid {kind}");
    let value = match kind {
        "Real" => Value::Real(text.trim().parse().ok().filter(|x: &f64| x.is_finite()).ok_or_else(bad)?),
        "Integer" | "Enumeration" => Value::Integer(text.trim().parse().map_err(|_| bad())?),
        "Boolean" => Value::Boolean(match text {
            "true" | "1" => true,
            "false" | "0" => false,
            _ => return Err(bad()),
        }),
        "String" => Value::String(text.to_string()),
        other => {
            return Err(format!(
                "{where_}: parameter '{name}': SSV type {other} is not supported (Real, Integer, Enumeration, Boolean, String)"
            ))
        }
    };
    Ok((name, value))
}

/// The parameters of an `ssv:ParameterSet` element, those starting with `prefix` (which is
/// removed), into `out`.
fn parameter_set(set: Node, prefix: &str, where_: &str, out: &mut Vec<(String, Value)>) -> Result<(), String> {
    for p in children(set, SSV, "Parameters").flat_map(|ps| children(ps, SSV, "Parameter")) {
        let (name, value) = parameter(p, where_)?;
        let Some(name) = name.strip_prefix(prefix) else { continue };
        match out.iter_mut().find(|(n, _)| n == name) {
            Some(slot) => slot.1 = value,
            None => out.push((name.to_string(), value)),
        }
    }
    Ok(())
}

impl SystemStructure {
    /// Parses the text of a `SystemStructure.ssd`. `file(path)` gives the text of a file of
    /// the archive (for parameter bindings to `.ssv` files); `None` when there is no archive.
    pub fn parse(xml: &str, file: &dyn Fn(&str) -> Option<Result<String, String>>) -> Result<SystemStructure, String> {
        let doc = roxmltree::Document::parse(xml).map_err(|e| format!("SystemStructure.ssd: not well-formed XML ({e})"))?;
        Self::from_document(&doc, file).map_err(|e| format!("SystemStructure.ssd: {e}"))
    }

    fn from_document(doc: &roxmltree::Document, file: &dyn Fn(&str) -> Option<Result<String, String>>) -> Result<SystemStructure, String> {
        let root = doc.root_element();
        if !is(&root, SSD, "SystemStructureDescription") {
            return Err(format!("the root element {} is not an SSP 1.0 ssd:SystemStructureDescription ({SSD})", describe(root)));
        }
        let systems: Vec<Node> = children(root, SSD, "System").collect();
        let system = match systems.as_slice() {
            [s] => *s,
            [] => return Err("no ssd:System".into()),
            _ => return Err(format!("{} ssd:System elements (one is expected)", systems.len())),
        };
        let mut components: Vec<Component> = Vec::new();
        for el in children(system, SSD, "Elements").flat_map(elements) {
            let what = el.tag_name().name();
            let name = el.attribute("name").unwrap_or("?");
            if !is(&el, SSD, "Component") {
                return Err(format!("element '{name}' is a {what}: only a flat system of FMU components is supported"));
            }
            let kind = el.attribute("type").unwrap_or(FMU_TYPE);
            if kind != FMU_TYPE {
                return Err(format!("component '{name}' has type {kind}, not an FMU ({FMU_TYPE})"));
            }
            if components.iter().any(|c| c.name == name) {
                return Err(format!("two components are named '{name}'"));
            }
            let source = attr(el, "source")?;
            let source = source.strip_prefix("./").unwrap_or(source).to_string();
            let mut connectors = Vec::new();
            for c in children(el, SSD, "Connectors").flat_map(|cs| children(cs, SSD, "Connector")) {
                connectors.push(Connector { name: attr(c, "name")?.to_string(), kind: attr(c, "kind")?.to_string() });
            }
            let mut parameters = Vec::new();
            for b in children(el, SSD, "ParameterBindings").flat_map(|b| children(b, SSD, "ParameterBinding")) {
                let prefix = b.attribute("prefix").unwrap_or("");
                if let Some(m) = children(b, SSD, "ParameterMapping").next() {
                    return Err(format!("component '{name}': a parameter binding with an {} is not supported", describe(m)));
                }
                if let Some(src) = b.attribute("source") {
                    let path = src.strip_prefix("./").unwrap_or(src);
                    let text = match file(path) {
                        None => {
                            return Err(format!("component '{name}': parameter binding from '{src}' needs the archive, not the .ssd alone"))
                        }
                        Some(Err(e)) => return Err(format!("component '{name}': parameter binding source '{src}': {e}")),
                        Some(Ok(text)) => text,
                    };
                    let ssv = roxmltree::Document::parse(&text).map_err(|e| format!("{src}: not well-formed XML ({e})"))?;
                    let set = ssv.root_element();
                    if !is(&set, SSV, "ParameterSet") {
                        return Err(format!("component '{name}': '{src}' is not an ssv:ParameterSet"));
                    }
                    parameter_set(set, prefix, src, &mut parameters)?;
                }
                for set in children(b, SSD, "ParameterValues").flat_map(|v| children(v, SSV, "ParameterSet")) {
                    parameter_set(set, prefix, &format!("{name} (inline)"), &mut parameters)?;
                }
            }
            components.push(Component { name: name.to_string(), source, connectors, parameters });
        }
        let mut connections = Vec::new();
        for c in children(system, SSD, "Connections").flat_map(|cs| children(cs, SSD, "Connection")) {
            let start_connector = attr(c, "startConnector")?.to_string();
            let end_connector = attr(c, "endConnector")?.to_string();
            let (Some(a), Some(b)) = (c.attribute("startElement"), c.attribute("endElement")) else {
                return Err(format!("a connection to the system's own connectors ({start_connector} -> {end_connector}) is not supported"));
            };
            for x in [a, b] {
                if !components.iter().any(|k| k.name == x) {
                    return Err(format!("connection {a}.{start_connector} -> {b}.{end_connector} names unknown element '{x}'"));
                }
            }
            let (mut factor, mut offset) = (1.0, 0.0);
            for t in elements(c) {
                match t.tag_name().name() {
                    "LinearTransformation" => {
                        if t.attribute("factor").is_some() {
                            factor = number(t, "factor")?;
                        }
                        if t.attribute("offset").is_some() {
                            offset = number(t, "offset")?;
                        }
                    }
                    "Annotations" | "ConnectionGeometry" => {}
                    other => return Err(format!("connection {a}.{start_connector} -> {b}.{end_connector}: {other} is not supported")),
                }
            }
            connections.push(Connection {
                start_element: a.to_string(),
                start_connector,
                end_element: b.to_string(),
                end_connector,
                factor,
                offset,
            });
        }
        let need = "a master needs a DefaultExperiment with a stopTime and the communication step as its OSP FixedStepAlgorithm annotation (baseStepSize)";
        let de = children(root, SSD, "DefaultExperiment").next().ok_or_else(|| format!("no ssd:DefaultExperiment: {need}"))?;
        let start_time = if de.attribute("startTime").is_some() { number(de, "startTime")? } else { 0.0 };
        if de.attribute("stopTime").is_none() {
            return Err(format!("the DefaultExperiment has no stopTime: {need}"));
        }
        let stop_time = number(de, "stopTime")?;
        let alg = children(de, SSD, "Annotations")
            .flat_map(|a| children(a, SSC, "Annotation"))
            .flat_map(|a| children(a, OSP, "Algorithm"))
            .flat_map(|a| children(a, OSP, "FixedStepAlgorithm"))
            .next()
            .ok_or_else(|| format!("the DefaultExperiment has no OSP FixedStepAlgorithm annotation: {need}"))?;
        let step = number(alg, "baseStepSize")?;
        if step <= 0.0 {
            return Err(format!("baseStepSize {step} is not a positive step"));
        }
        let name = root.attribute("name").unwrap_or("").to_string();
        Ok(SystemStructure { name, components, connections, start_time, stop_time, step })
    }

    /// Reads the SSD of an SSP archive (with its `.ssv` files), or an `.ssd` file alone.
    pub fn read(path: &Path) -> Result<SystemStructure, String> {
        let shown = path.display();
        if path.extension().is_some_and(|e| e == "ssd") {
            let xml = std::fs::read_to_string(path).map_err(|e| format!("{shown}: {e}"))?;
            return SystemStructure::parse(&xml, &|_| None).map_err(|e| format!("{shown}: {e}"));
        }
        let f = std::fs::File::open(path).map_err(|e| format!("{shown}: {e}"))?;
        let z = zip::ZipArchive::new(f).map_err(|e| format!("{shown}: not an SSP archive (not a zip file: {e})"))?;
        let z = std::cell::RefCell::new(z);
        let read = |name: &str| -> Option<Result<String, String>> {
            let mut z = z.borrow_mut();
            let mut entry = match z.by_name(name) {
                Ok(e) => e,
                Err(_) => return Some(Err(format!("no {name} in the archive"))),
            };
            let mut text = String::new();
            Some(entry.read_to_string(&mut text).map(|_| text).map_err(|e| format!("{name}: {e}")))
        };
        let xml = match read("SystemStructure.ssd") {
            Some(Ok(x)) => x,
            Some(Err(_)) | None => return Err(format!("{shown}: no SystemStructure.ssd in the archive")),
        };
        SystemStructure::parse(&xml, &read).map_err(|e| format!("{shown}: {e}"))
    }

    pub fn component(&self, name: &str) -> Option<&Component> {
        self.components.iter().find(|c| c.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
  xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" version="1.0" name="demo">"#;
    const EXPERIMENT: &str = r#"<ssd:DefaultExperiment startTime="0" stopTime="2.5"><ssd:Annotations>
  <ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.001"/></osp:Algorithm></ssc:Annotation>
  </ssd:Annotations></ssd:DefaultExperiment>"#;

    fn doc(system: &str, experiment: &str) -> String {
        format!("{HEAD}<ssd:System name=\"S\">{system}</ssd:System>{experiment}</ssd:SystemStructureDescription>")
    }

    fn good_system() -> String {
        r#"<ssd:Elements>
  <ssd:Component name="a" type="application/x-fmu-sharedlibrary" source="./resources/A.fmu">
    <ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
      <ssd:Connector name="obs" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
    <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
      <ssv:ParameterSet version="1.0" name="parameters"><ssv:Parameters>
        <ssv:Parameter name="k"><ssv:Real value="0.1"/></ssv:Parameter>
        <ssv:Parameter name="n"><ssv:Integer value="3"/></ssv:Parameter>
        <ssv:Parameter name="on"><ssv:Boolean value="true"/></ssv:Parameter>
        <ssv:Parameter name="s"><ssv:String value="x y"/></ssv:Parameter>
        <ssv:Parameter name="k"><ssv:Real value="0.25"/></ssv:Parameter>
      </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
  </ssd:Component>
  <ssd:Component name="b" source="resources/B.fmu"><ssd:Connectors><ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector></ssd:Connectors></ssd:Component>
</ssd:Elements>
<ssd:Connections>
  <ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u"/>
  <ssd:Connection startElement="b" startConnector="v" endElement="a" endConnector="w"><ssc:LinearTransformation factor="2" offset="-1"/></ssd:Connection>
</ssd:Connections>"#
            .to_string()
    }

    fn parse(xml: &str) -> Result<SystemStructure, String> {
        SystemStructure::parse(xml, &|_| None)
    }

    fn error(xml: &str) -> String {
        parse(xml).expect_err("malformed input accepted")
    }

    #[test]
    fn reads_components_connectors_parameters_connections_and_experiment() {
        let s = parse(&doc(&good_system(), EXPERIMENT)).unwrap();
        assert_eq!(s.name, "demo");
        assert_eq!(s.components.len(), 2);
        let a = &s.components[0];
        assert_eq!((a.name.as_str(), a.source.as_str()), ("a", "resources/A.fmu"));
        assert_eq!(
            a.connectors,
            vec![Connector { name: "y".into(), kind: "output".into() }, Connector { name: "obs".into(), kind: "output".into() }]
        );
        // a repeated name keeps its first place and takes the last value (dict update)
        assert_eq!(
            a.parameters,
            vec![
                ("k".into(), Value::Real(0.25)),
                ("n".into(), Value::Integer(3)),
                ("on".into(), Value::Boolean(true)),
                ("s".into(), Value::String("x y".into()))
            ]
        );
        assert!(s.components[1].parameters.is_empty());
        assert_eq!(s.connections.len(), 2);
        assert_eq!((s.connections[0].factor, s.connections[0].offset), (1.0, 0.0));
        assert_eq!((s.connections[1].factor, s.connections[1].offset), (2.0, -1.0));
        assert_eq!((s.start_time, s.stop_time, s.step), (0.0, 2.5, 0.001));
    }

    #[test]
    fn reads_ssv_files_with_a_prefix_from_the_archive() {
        let system = r#"<ssd:Elements><ssd:Component name="a" source="resources/A.fmu"><ssd:ParameterBindings>
            <ssd:ParameterBinding source="./params.ssv" prefix="a."/></ssd:ParameterBindings></ssd:Component></ssd:Elements>"#;
        let ssv = r#"<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="p">
            <ssv:Parameters><ssv:Parameter name="a.k"><ssv:Real value="2"/></ssv:Parameter>
            <ssv:Parameter name="other.k"><ssv:Real value="3"/></ssv:Parameter></ssv:Parameters></ssv:ParameterSet>"#;
        let file = |p: &str| Some(if p == "params.ssv" { Ok(ssv.to_string()) } else { Err(format!("no {p} in the archive")) });
        let s = SystemStructure::parse(&doc(system, EXPERIMENT), &file).unwrap();
        assert_eq!(s.components[0].parameters, vec![("k".into(), Value::Real(2.0))]);
        let e = parse(&doc(system, EXPERIMENT)).unwrap_err();
        assert!(e.contains("needs the archive"), "{e}");
        let missing = |p: &str| Some(Err(format!("no {p} in the archive")));
        let e = SystemStructure::parse(&doc(system, EXPERIMENT), &missing).unwrap_err();
        assert!(e.contains("'./params.ssv'") && e.contains("no params.ssv in the archive"), "{e}");
    }

    #[test]
    fn refuses_malformed_input_naming_what_is_wrong() {
        let cases: Vec<(String, &str)> = vec![
            ("<not xml".into(), "not well-formed XML"),
            ("<root/>".into(), "is not an SSP 1.0 ssd:SystemStructureDescription"),
            (format!("{HEAD}{EXPERIMENT}</ssd:SystemStructureDescription>"), "no ssd:System"),
            (doc(&good_system(), ""), "no ssd:DefaultExperiment"),
            (doc(&good_system(), r#"<ssd:DefaultExperiment startTime="0"/>"#), "has no stopTime"),
            (doc(&good_system(), r#"<ssd:DefaultExperiment stopTime="1"/>"#), "no OSP FixedStepAlgorithm"),
            (doc(&good_system(), &EXPERIMENT.replace("0.001", "-1")), "not a positive step"),
            (doc(&good_system(), &EXPERIMENT.replace("0.001", "abc")), "baseStepSize=\"abc\" is not a number"),
            (doc(&good_system(), &EXPERIMENT.replace("2.5", "inf")), "stopTime=\"inf\" is not finite"),
            (
                doc(r#"<ssd:Elements><ssd:System name="inner"/></ssd:Elements>"#, EXPERIMENT),
                "element 'inner' is a System: only a flat system of FMU components is supported",
            ),
            (
                doc(r#"<ssd:Elements><ssd:SignalDictionaryReference name="d"/></ssd:Elements>"#, EXPERIMENT),
                "element 'd' is a SignalDictionaryReference",
            ),
            (
                doc(
                    r#"<ssd:Elements><ssd:Component name="x" type="application/x-ssp-package" source="x.ssp"/></ssd:Elements>"#,
                    EXPERIMENT,
                ),
                "component 'x' has type application/x-ssp-package, not an FMU",
            ),
            (
                doc(r#"<ssd:Elements><ssd:Component name="x"/></ssd:Elements>"#, EXPERIMENT),
                "<Component name=\"x\"> has no attribute 'source'",
            ),
            (
                doc(r#"<ssd:Elements><ssd:Component name="x" source="a"/><ssd:Component name="x" source="b"/></ssd:Elements>"#, EXPERIMENT),
                "two components are named 'x'",
            ),
            (good_system().replace("endElement=\"b\"", "endElement=\"c\""), "names unknown element 'c'"),
            (good_system().replace("startElement=\"a\" ", ""), "system's own connectors (y -> u) is not supported"),
            (
                good_system().replace("<ssc:LinearTransformation factor=\"2\" offset=\"-1\"/>", "<ssc:MapTransformation/>"),
                "connection b.v -> a.w: MapTransformation is not supported",
            ),
            (good_system().replace("factor=\"2\"", "factor=\"two\""), "factor=\"two\" is not a number"),
            (
                good_system().replace("<ssv:Real value=\"0.1\"/>", "<ssv:Real value=\"nan\"/>"),
                "parameter 'k': value \"nan\" is not a valid Real",
            ),
            (
                good_system().replace("<ssv:Integer value=\"3\"/>", "<ssv:Integer value=\"3.5\"/>"),
                "parameter 'n': value \"3.5\" is not a valid Integer",
            ),
            (
                good_system().replace("<ssv:Boolean value=\"true\"/>", "<ssv:Boolean value=\"yes\"/>"),
                "value \"yes\" is not a valid Boolean",
            ),
            (good_system().replace("<ssv:String value=\"x y\"/>", "<ssv:Binary value=\"00\"/>"), "SSV type Binary is not supported"),
            (good_system().replace("<ssv:Real value=\"0.1\"/>", ""), "parameter 'k' has 0 value elements"),
            (good_system().replace("<ssv:Real value=\"0.1\"/>", "<ssv:Real/>"), "parameter 'k': <Real> has no attribute 'value'"),
            (
                good_system().replace("<ssd:ParameterValues>", "<ssd:ParameterMapping/><ssd:ParameterValues>"),
                "component 'a': a parameter binding with an <ParameterMapping> is not supported",
            ),
        ];
        for (xml, want) in cases {
            let xml = if xml.starts_with("<ssd:Elements>") { doc(&xml, EXPERIMENT) } else { xml };
            let e = error(&xml);
            assert!(e.starts_with("SystemStructure.ssd: "), "{e}");
            assert!(e.contains(want), "expected '{want}' in: {e}");
        }
    }

    #[test]
    fn archive_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("missing.ssp");
        let e = SystemStructure::read(&missing).unwrap_err();
        assert!(e.contains("missing.ssp"), "{e}");
        let junk = dir.path().join("junk.ssp");
        std::fs::write(&junk, b"not a zip").unwrap();
        let e = SystemStructure::read(&junk).unwrap_err();
        assert!(e.contains("junk.ssp: not an SSP archive"), "{e}");
        let empty = dir.path().join("empty.ssp");
        let mut z = zip::ZipWriter::new(std::fs::File::create(&empty).unwrap());
        z.start_file("other.txt", zip::write::SimpleFileOptions::default()).unwrap();
        z.finish().unwrap();
        let e = SystemStructure::read(&empty).unwrap_err();
        assert!(e.contains("empty.ssp: no SystemStructure.ssd in the archive"), "{e}");
        let ssd = dir.path().join("alone.ssd");
        std::fs::write(&ssd, doc(&good_system(), EXPERIMENT)).unwrap();
        assert_eq!(SystemStructure::read(&ssd).unwrap().components.len(), 2);
    }
}
