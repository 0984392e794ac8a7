//! A serde model of the FMI 2.0 `modelDescription.xml` schema (the parts a co-simulation
//! FMU uses), written with quick-xml. Attribute fields are `@name`; optional elements and
//! attributes are skipped when absent, so no empty `<InitialUnknowns/>` is ever written and
//! `dependencies=""` can be.

use serde::{Deserialize, Serialize};

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(rename = "fmiModelDescription")]
pub struct FmiModelDescription {
    #[serde(rename = "@fmiVersion")]
    pub fmi_version: String,
    #[serde(rename = "@modelName")]
    pub model_name: String,
    #[serde(rename = "@guid")]
    pub guid: String,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none", default)]
    pub description: Option<String>,
    #[serde(rename = "@author", skip_serializing_if = "Option::is_none", default)]
    pub author: Option<String>,
    #[serde(rename = "@version", skip_serializing_if = "Option::is_none", default)]
    pub version: Option<String>,
    #[serde(rename = "@license", skip_serializing_if = "Option::is_none", default)]
    pub license: Option<String>,
    #[serde(rename = "@generationTool", skip_serializing_if = "Option::is_none", default)]
    pub generation_tool: Option<String>,
    #[serde(rename = "@generationDateAndTime", skip_serializing_if = "Option::is_none", default)]
    pub generation_date_and_time: Option<String>,
    #[serde(rename = "@variableNamingConvention")]
    pub variable_naming_convention: String,
    #[serde(rename = "@numberOfEventIndicators")]
    pub number_of_event_indicators: u32,
    #[serde(rename = "CoSimulation")]
    pub co_simulation: CoSimulation,
    #[serde(rename = "UnitDefinitions", skip_serializing_if = "Option::is_none", default)]
    pub unit_definitions: Option<UnitDefinitions>,
    #[serde(rename = "LogCategories", skip_serializing_if = "Option::is_none", default)]
    pub log_categories: Option<LogCategories>,
    #[serde(rename = "DefaultExperiment", skip_serializing_if = "Option::is_none", default)]
    pub default_experiment: Option<DefaultExperiment>,
    #[serde(rename = "ModelVariables")]
    pub model_variables: ModelVariables,
    #[serde(rename = "ModelStructure")]
    pub model_structure: ModelStructure,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct CoSimulation {
    #[serde(rename = "@modelIdentifier")]
    pub model_identifier: String,
    #[serde(rename = "@needsExecutionTool")]
    pub needs_execution_tool: bool,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    pub can_handle_variable_communication_step_size: bool,
    #[serde(rename = "@canInterpolateInputs")]
    pub can_interpolate_inputs: bool,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    pub max_output_derivative_order: u32,
    #[serde(rename = "@canRunAsynchronuously")]
    pub can_run_asynchronuously: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    pub can_be_instantiated_only_once_per_process: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    pub can_not_use_memory_management_functions: bool,
    #[serde(rename = "@canGetAndSetFMUstate")]
    pub can_get_and_set_fmu_state: bool,
    #[serde(rename = "@canSerializeFMUstate")]
    pub can_serialize_fmu_state: bool,
    #[serde(rename = "@providesDirectionalDerivative")]
    pub provides_directional_derivative: bool,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct UnitDefinitions {
    #[serde(rename = "Unit")]
    pub units: Vec<UnitXml>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct UnitXml {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "BaseUnit")]
    pub base_unit: BaseUnit,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct BaseUnit {
    #[serde(rename = "@kg", skip_serializing_if = "Option::is_none", default)]
    pub kg: Option<i32>,
    #[serde(rename = "@m", skip_serializing_if = "Option::is_none", default)]
    pub m: Option<i32>,
    #[serde(rename = "@s", skip_serializing_if = "Option::is_none", default)]
    pub s: Option<i32>,
    #[serde(rename = "@A", skip_serializing_if = "Option::is_none", default)]
    pub a: Option<i32>,
    #[serde(rename = "@K", skip_serializing_if = "Option::is_none", default)]
    pub k: Option<i32>,
    #[serde(rename = "@mol", skip_serializing_if = "Option::is_none", default)]
    pub mol: Option<i32>,
    #[serde(rename = "@cd", skip_serializing_if = "Option::is_none", default)]
    pub cd: Option<i32>,
    #[serde(rename = "@rad", skip_serializing_if = "Option::is_none", default)]
    pub rad: Option<i32>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct LogCategories {
    #[serde(rename = "Category")]
    pub categories: Vec<Category>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Category {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none", default)]
    pub description: Option<String>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct DefaultExperiment {
    #[serde(rename = "@startTime", skip_serializing_if = "Option::is_none", default)]
    pub start_time: Option<String>,
    #[serde(rename = "@stopTime", skip_serializing_if = "Option::is_none", default)]
    pub stop_time: Option<String>,
    #[serde(rename = "@tolerance", skip_serializing_if = "Option::is_none", default)]
    pub tolerance: Option<String>,
    #[serde(rename = "@stepSize", skip_serializing_if = "Option::is_none", default)]
    pub step_size: Option<String>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct ModelVariables {
    #[serde(rename = "ScalarVariable")]
    pub variables: Vec<ScalarVariable>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct ScalarVariable {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@valueReference")]
    pub value_reference: u32,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none", default)]
    pub description: Option<String>,
    #[serde(rename = "@causality", skip_serializing_if = "Option::is_none", default)]
    pub causality: Option<String>,
    #[serde(rename = "@variability", skip_serializing_if = "Option::is_none", default)]
    pub variability: Option<String>,
    #[serde(rename = "@initial", skip_serializing_if = "Option::is_none", default)]
    pub initial: Option<String>,
    #[serde(rename = "Real", skip_serializing_if = "Option::is_none", default)]
    pub real: Option<RealXml>,
    #[serde(rename = "Integer", skip_serializing_if = "Option::is_none", default)]
    pub integer: Option<IntegerXml>,
    #[serde(rename = "Boolean", skip_serializing_if = "Option::is_none", default)]
    pub boolean: Option<BooleanXml>,
    #[serde(rename = "String", skip_serializing_if = "Option::is_none", default)]
    pub string: Option<StringXml>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct RealXml {
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none", default)]
    pub unit: Option<String>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none", default)]
    pub min: Option<String>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none", default)]
    pub max: Option<String>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none", default)]
    pub start: Option<String>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct IntegerXml {
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none", default)]
    pub min: Option<String>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none", default)]
    pub max: Option<String>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none", default)]
    pub start: Option<String>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct BooleanXml {
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none", default)]
    pub start: Option<String>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct StringXml {
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none", default)]
    pub start: Option<String>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct ModelStructure {
    #[serde(rename = "Outputs", skip_serializing_if = "Option::is_none", default)]
    pub outputs: Option<Unknowns>,
    #[serde(rename = "InitialUnknowns", skip_serializing_if = "Option::is_none", default)]
    pub initial_unknowns: Option<Unknowns>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Unknowns {
    #[serde(rename = "Unknown")]
    pub unknowns: Vec<Unknown>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Unknown {
    #[serde(rename = "@index")]
    pub index: u32,
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none", default)]
    pub dependencies: Option<String>,
}
