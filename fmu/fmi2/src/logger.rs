//! The importer's logger callback, filtered by `loggingOn` and the enabled categories.

use std::ffi::{CStr, CString};

use super::ffi::{fmi2CallbackLogger, fmi2ComponentEnvironment, fmi2Status};
use super::model::LogCategory;

/// Sends log lines to the importer through `fmi2CallbackLogger`.
pub struct Logger {
    callback: fmi2CallbackLogger,
    environment: fmi2ComponentEnvironment,
    instance_name: CString,
    logging_on: bool,
    enabled: [bool; LogCategory::ALL.len()],
}

// SAFETY: the callback and its environment pointer belong to the importer, which
// serialises calls into one instance (FMI 2.0 §2.1.5: an instance is used from one
// thread at a time). Nothing here is shared between instances.
unsafe impl Send for Logger {}

impl Logger {
    pub fn new(
        callback: fmi2CallbackLogger,
        environment: fmi2ComponentEnvironment,
        instance_name: &str,
        logging_on: bool,
    ) -> Self {
        Self {
            callback,
            environment,
            instance_name: to_c_string(instance_name),
            logging_on,
            enabled: [true; LogCategory::ALL.len()],
        }
    }

    /// `fmi2SetDebugLogging`: an empty category list enables all categories.
    /// Returns the names that are not declared.
    pub fn configure(&mut self, logging_on: bool, categories: &[&str]) -> Vec<String> {
        self.logging_on = logging_on;
        if categories.is_empty() {
            self.enabled = [logging_on; LogCategory::ALL.len()];
            return Vec::new();
        }
        let mut unknown = Vec::new();
        self.enabled = [!logging_on; LogCategory::ALL.len()];
        for name in categories {
            match LogCategory::ALL.iter().position(|c| c.name() == *name) {
                Some(index) => self.enabled[index] = logging_on,
                None => unknown.push((*name).to_owned()),
            }
        }
        unknown
    }

    pub fn log(&self, status: fmi2Status, category: LogCategory, message: &str) {
        let index = LogCategory::ALL
            .iter()
            .position(|c| *c == category)
            .unwrap_or(0);
        if !self.logging_on || !self.enabled[index] {
            return;
        }
        Self::send(
            self.callback,
            self.environment,
            &self.instance_name,
            status,
            category,
            message,
        );
    }

    /// Logs regardless of `loggingOn`: used when instantiation fails, before any
    /// instance (and so any setting) exists.
    pub fn log_unfiltered(
        callback: fmi2CallbackLogger,
        environment: fmi2ComponentEnvironment,
        instance_name: &str,
        status: fmi2Status,
        category: LogCategory,
        message: &str,
    ) {
        Self::send(
            callback,
            environment,
            &to_c_string(instance_name),
            status,
            category,
            message,
        );
    }

    fn send(
        callback: fmi2CallbackLogger,
        environment: fmi2ComponentEnvironment,
        instance_name: &CStr,
        status: fmi2Status,
        category: LogCategory,
        message: &str,
    ) {
        let Some(callback) = callback else { return };
        let category = to_c_string(category.name());
        let message = to_c_string(message);
        // SAFETY: the callback comes from the importer's fmi2CallbackFunctions; every
        // string is NUL-terminated and outlives the call; the "%s" format consumes
        // exactly the one variadic argument passed.
        unsafe {
            callback(
                environment,
                instance_name.as_ptr(),
                status,
                category.as_ptr(),
                c"%s".as_ptr(),
                message.as_ptr(),
            );
        }
    }
}

/// A C string of `text`, with interior NULs (which C cannot carry) replaced.
pub fn to_c_string(text: &str) -> CString {
    CString::new(text.replace('\0', "\u{FFFD}")).unwrap_or_default()
}
