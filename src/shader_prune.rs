//! Removes the code a specialised kernel can never run. Once its `override` constants have
//! values, an `if` whose condition is known keeps only the branch it takes, statements after
//! a `return`, `break` or `continue` go, and the functions, globals and expressions nothing
//! uses any more are compacted away.
//!
//! A condition is known when it is a constant, its negation, or a value that only constants
//! reach: the local variable naga's front end stores a short-circuit `FEATURE_X && rest`
//! into, and the result of a call to a function that always returns the same known value
//! (`fn material_has_sheen(..) -> bool { return FEATURE_SHEEN && ...; }`). That is how the
//! kernels spell their gates (shaders/lib/features.wgsl).
//!
//! Why here and not only in the driver: the driver's compiler removes that code too, but only
//! after it has translated and inlined all of it. On lavapipe that front end is most of a
//! pipeline's creation time and is paid on every run (Mesa's disk cache holds only the machine
//! code), so a Lambertian scene's kernel paid for translating glass on every start.
//!
//! The pass only deletes code that cannot run, so the kernel computes exactly what it did.
//!
//! This file is also compiled by build.rs (through shader_build.rs), so it uses nothing but
//! naga and `std`.

use std::collections::{HashMap, HashSet};

use naga::{Block, Expression, Function, Handle, Literal, LocalVariable, Statement, UnaryOperator};

/// Prunes every function of `module` and compacts it. The caller revalidates the result.
pub fn prune(module: &mut naga::Module) {
    // naga orders the function arena so that a callee comes before its callers, so one pass
    // in order knows every callee's constant result before it meets a call.
    let mut returns: HashMap<Handle<Function>, bool> = HashMap::new();
    for (handle, function) in module.functions.iter_mut() {
        let pruner = Pruner::new(&module.constants, &module.global_expressions, &returns);
        if let Some(value) = pruner.run(function) {
            returns.insert(handle, value);
        }
    }
    for entry_point in module.entry_points.iter_mut() {
        let pruner = Pruner::new(&module.constants, &module.global_expressions, &returns);
        pruner.run(&mut entry_point.function);
    }
    naga::compact::compact(module, naga::compact::KeepUnused::No);
}

/// The pass over one function.
struct Pruner<'a> {
    constants: &'a naga::Arena<naga::Constant>,
    global_expressions: &'a naga::Arena<Expression>,
    /// The functions pruned so far that always return a known `bool`.
    returns: &'a HashMap<Handle<Function>, bool>,
    /// Expressions of this function whose value is known where they are evaluated.
    known: HashMap<Handle<Expression>, bool>,
}

/// The known `bool` values of local variables at one point of a block.
type Locals = HashMap<Handle<LocalVariable>, bool>;

impl<'a> Pruner<'a> {
    fn new(
        constants: &'a naga::Arena<naga::Constant>,
        global_expressions: &'a naga::Arena<Expression>,
        returns: &'a HashMap<Handle<Function>, bool>,
    ) -> Self {
        Pruner {
            constants,
            global_expressions,
            returns,
            known: HashMap::new(),
        }
    }

    /// Prunes `function` and returns the value it always returns, when that is known.
    fn run(mut self, function: &mut Function) -> Option<bool> {
        let mut body = std::mem::take(&mut function.body);
        self.block(function, &mut body, &mut Locals::new());
        function.body = body;
        drop_dead_names(function);
        self.constant_result(function)
    }

    /// The value of `expression` in `function`, where nothing at run time decides it.
    fn boolean(&self, function: &Function, expression: Handle<Expression>) -> Option<bool> {
        if let Some(&value) = self.known.get(&expression) {
            return Some(value);
        }
        match function.expressions[expression] {
            Expression::Literal(Literal::Bool(value)) => Some(value),
            Expression::Constant(constant) => {
                match self.global_expressions[self.constants[constant].init] {
                    Expression::Literal(Literal::Bool(value)) => Some(value),
                    _ => None,
                }
            }
            Expression::Unary {
                op: UnaryOperator::LogicalNot,
                expr,
            } => self.boolean(function, expr).map(|value| !value),
            _ => None,
        }
    }

    /// Prunes `block`, which runs with `locals` known on entry; leaves in `locals` what is
    /// known after it.
    fn block(&mut self, function: &Function, block: &mut Block, locals: &mut Locals) {
        let statements = std::mem::take(block);
        for (mut statement, span) in statements.span_into_iter() {
            match statement {
                Statement::Emit(ref range) => {
                    // A load is evaluated where it is emitted, so it sees the locals here.
                    for expression in range.clone() {
                        if let Expression::Load { pointer } = function.expressions[expression] {
                            if let Expression::LocalVariable(local) = function.expressions[pointer]
                            {
                                if let Some(&value) = locals.get(&local) {
                                    self.known.insert(expression, value);
                                }
                            }
                        }
                    }
                }
                Statement::Store { pointer, value } => {
                    if let Expression::LocalVariable(local) = function.expressions[pointer] {
                        match self.boolean(function, value) {
                            Some(value) => locals.insert(local, value),
                            None => locals.remove(&local),
                        };
                    }
                }
                Statement::If {
                    condition,
                    ref mut accept,
                    ref mut reject,
                } => {
                    if let Some(value) = self.boolean(function, condition) {
                        let mut taken = std::mem::take(if value { accept } else { reject });
                        self.block(function, &mut taken, locals);
                        let ends = taken.last().is_some_and(is_terminator);
                        block.extend_block(taken);
                        if ends {
                            return;
                        }
                        continue;
                    }
                    self.block(function, accept, &mut locals.clone());
                    self.block(function, reject, &mut locals.clone());
                    locals.clear();
                }
                Statement::Block(ref mut inner) => self.block(function, inner, locals),
                Statement::Switch { ref mut cases, .. } => {
                    for case in cases.iter_mut() {
                        self.block(function, &mut case.body, &mut locals.clone());
                    }
                    locals.clear();
                }
                Statement::Loop {
                    ref mut body,
                    ref mut continuing,
                    ..
                } => {
                    // A later iteration sees the stores of an earlier one: nothing is known.
                    self.block(function, body, &mut Locals::new());
                    self.block(function, continuing, &mut Locals::new());
                    locals.clear();
                }
                Statement::Call {
                    function: callee,
                    result,
                    ..
                } => {
                    // A callee may store through a pointer to any local it was given.
                    locals.clear();
                    if let (Some(result), Some(&value)) = (result, self.returns.get(&callee)) {
                        self.known.insert(result, value);
                    }
                }
                _ => {}
            }
            let ends = is_terminator(&statement);
            block.push(statement, span);
            if ends {
                return;
            }
        }
    }

    /// The value a pruned function always returns: its body ends in its only `return`, and
    /// that returns a known value.
    fn constant_result(&self, function: &Function) -> Option<bool> {
        let Some(Statement::Return { value: Some(value) }) = function.body.last() else {
            return None;
        };
        let mut returns = 0;
        count_returns(&function.body, &mut returns);
        if returns != 1 {
            return None;
        }
        self.boolean(function, *value)
    }
}

/// A `let` names its expression, and compaction keeps every named expression alive: the name
/// of a call's result in removed code would keep a function nothing calls any more.
fn drop_dead_names(function: &mut Function) {
    let mut produced = HashSet::new();
    visit(&function.body, &mut |statement| match *statement {
        Statement::Emit(ref range) => produced.extend(range.clone()),
        Statement::Call {
            result: Some(result),
            ..
        }
        | Statement::Atomic {
            result: Some(result),
            ..
        }
        | Statement::WorkGroupUniformLoad { result, .. } => {
            produced.insert(result);
        }
        _ => {}
    });
    let expressions = &function.expressions;
    function
        .named_expressions
        .retain(|handle, _| expressions[*handle].needs_pre_emit() || produced.contains(handle));
}

fn count_returns(block: &Block, returns: &mut usize) {
    visit(block, &mut |statement| {
        if let Statement::Return { .. } = statement {
            *returns += 1;
        }
    });
}

/// Calls `f` on every statement of `block` and of the blocks nested in it.
fn visit(block: &Block, f: &mut impl FnMut(&Statement)) {
    for statement in block.iter() {
        f(statement);
        match *statement {
            Statement::Block(ref inner) => visit(inner, f),
            Statement::If {
                ref accept,
                ref reject,
                ..
            } => {
                visit(accept, f);
                visit(reject, f);
            }
            Statement::Switch { ref cases, .. } => {
                for case in cases {
                    visit(&case.body, f);
                }
            }
            Statement::Loop {
                ref body,
                ref continuing,
                ..
            } => {
                visit(body, f);
                visit(continuing, f);
            }
            _ => {}
        }
    }
}

/// Whether nothing after `statement` in its block can run.
fn is_terminator(statement: &Statement) -> bool {
    matches!(
        statement,
        Statement::Return { .. } | Statement::Break | Statement::Continue | Statement::Kill
    )
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    /// A kernel with one gate of every shape the pass knows, and two it must leave alone.
    const KERNEL: &str = r#"
override ON: bool = true;
override OFF: bool = true;
@group(0) @binding(0) var<storage, read_write> out: array<u32>;

fn behind_off() -> u32 { return 1u; }
fn behind_not_on() -> u32 { return 2u; }
fn behind_on() -> u32 { return 3u; }
fn behind_short_circuit() -> u32 { return 4u; }
fn behind_constant_call() -> u32 { return 5u; }
fn behind_loop_store() -> u32 { return 6u; }
fn behind_call_store() -> u32 { return 7u; }
fn after_return() -> u32 { return 8u; }
fn behind_runtime_return() -> u32 { return 9u; }
fn has_off(x: u32) -> bool { return OFF && x > 3u; }
fn sometimes_off(x: u32) -> bool {
    if x > 5u { return true; }
    return OFF;
}
fn set_true(p: ptr<function, bool>) { *p = true; }

@compute @workgroup_size(1)
fn main() {
    var x = out[0];
    if OFF { x += behind_off(); }
    if !ON { x += behind_not_on(); }
    if ON { x += behind_on(); }
    if OFF && x > 2u { x += behind_short_circuit(); }
    if has_off(x) { x += behind_constant_call(); }
    if sometimes_off(x) { x += behind_runtime_return(); }
    var seen = false;
    for (var i = 0u; i < out[1]; i++) {
        if seen { x += behind_loop_store(); }
        seen = true;
    }
    var flag = false;
    set_true(&flag);
    if flag { x += behind_call_store(); }
    out[0] = x;
    if ON { return; }
    out[2] = after_return();
}
"#;

    fn functions(overrides: &[(&str, f64)]) -> Vec<String> {
        let module = naga::front::wgsl::parse_str(KERNEL).unwrap();
        let info = super::super::validator().validate(&module).unwrap();
        let label = Path::new("prune-test");
        let (module, info) =
            super::super::with_overrides(&module, &info, label, overrides).unwrap();
        // What is left still writes as SPIR-V.
        let options = naga::back::spv::Options::default();
        naga::back::spv::write_vec(&module, &info, &options, None).unwrap();
        let mut names: Vec<String> = module
            .functions
            .iter()
            .filter_map(|(_, f)| f.name.clone())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn code_behind_a_false_gate_is_removed_and_the_rest_is_kept() {
        let kept = functions(&[("ON", 1.0), ("OFF", 0.0)]);
        assert_eq!(
            kept,
            [
                "behind_call_store",
                "behind_loop_store",
                "behind_on",
                "behind_runtime_return",
                "has_off",
                "set_true",
                "sometimes_off",
            ]
        );
    }

    #[test]
    fn a_kernel_with_every_gate_open_keeps_everything_it_calls() {
        let kept = functions(&[("ON", 1.0), ("OFF", 1.0)]);
        for name in [
            "behind_off",
            "behind_short_circuit",
            "behind_constant_call",
            "behind_on",
        ] {
            assert!(
                kept.iter().any(|k| k == name),
                "{name} missing from {kept:?}"
            );
        }
        // `return` under an open gate ends the entry point; what follows never runs.
        assert!(!kept.iter().any(|k| k == "after_return"), "{kept:?}");
        assert!(!kept.iter().any(|k| k == "behind_not_on"), "{kept:?}");
    }

    #[test]
    fn without_overrides_nothing_is_pruned() {
        let kept = functions(&[]);
        // Every `fn` but the entry point `main`.
        let declared = KERNEL.matches("\nfn ").count() - 1;
        assert_eq!(kept.len(), declared, "{kept:?}");
    }
}
