//! The Rust backend: a unit struct per model with fixed-size array
//! functions, and its `sinew::System` implementation. Built as a
//! TokenStream with quote (the attribute macro returns it as is) and
//! pretty-printed with prettyplease for files.

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};

use super::{At, SINEW_VERSION, StatementBackend, type_name, walk};
use crate::expr::Func;
use crate::optimize::{
    CODE_NON_FINITE, CODE_SINGULAR, Expr, Function, Input, Kind, PIVOT_TOLERANCE, Program, Test,
    ZERO_TOLERANCE,
};
use crate::trig::Trig;

mod batch;

/// The model's code as tokens.
pub fn tokens(p: &Program) -> TokenStream {
    let ty = format_ident!("{}", type_name(&p.model_name));
    tokens_for(p, &ty, &quote!(pub))
}

/// The model's code for a type of the caller's choosing (the attribute
/// macro keeps the name and visibility the user wrote).
pub fn tokens_for(p: &Program, ty: &Ident, vis: &TokenStream) -> TokenStream {
    let mut ts = model_tokens(p, ty, vis);
    if uses_kernel(p) {
        let kernel = crate::trig::kernel_tokens();
        ts.extend(quote!(impl #ty { #kernel }));
    }
    ts
}

fn uses_kernel(p: &Program) -> bool {
    p.trig == Trig::Kernel && p.uses_sin_cos()
}

/// Everything but the trigonometric kernel's impl block.
fn model_tokens(p: &Program, ty: &Ident, vis: &TokenStream) -> TokenStream {
    let name = &p.model_name;
    let u = Literal::usize_unsuffixed;
    let (nq, nx, np, nc, ny) = (u(p.nq), u(p.nx()), u(p.np), u(p.nc), u(p.ny));
    let (nz, nu) = (u(p.nz), u(p.nu));
    let nqq = u(p.nq * p.nq);
    let znames = p.states.iter().map(|(n, _)| n.as_str());
    let unames = p.inputs.iter().map(|(n, _)| n.as_str());
    let udefaults = p.inputs.iter().map(|(_, d)| lit(*d));
    let pnames = p.parameters.iter().map(|(n, _)| n.as_str());
    let defaults = p.parameters.iter().map(|(_, d)| lit(*d));
    let cnames = p.coordinates.iter().map(|(n, _, _)| n.as_str());
    let onames = p.outputs.iter().map(String::as_str);
    let knames = p.constraints.iter().map(String::as_str);
    let nk = u(p.constraints.len());
    let init = p
        .coordinates
        .iter()
        .map(|c| lit(c.1))
        .chain(p.coordinates.iter().map(|c| lit(c.2)))
        .chain(p.states.iter().map(|z| lit(z.1)));
    let doc = format!(
        " The model `{name}` (from `{}`): M(q) q̈ = f(q, q̇, z, u), ż = g(q, q̇, z, u), x = [q; q̇; z].",
        p.source_file
    );
    let fns = p.functions.iter().map(|f| function(p, f));
    let batch = p
        .functions
        .iter()
        .find(|f| f.kind == Kind::Rhs)
        .map_or(quote!(), |f| batch::tokens(p, f));
    let hyperbolic = [Func::Tanh, Func::Sinh, Func::Cosh]
        .into_iter()
        .filter(|f| p.calls(*f))
        .map(crate::trig::hyperbolic_tokens);
    let atan2 = if p.calls_atan2() {
        crate::trig::atan2_tokens()
    } else {
        quote!()
    };
    let patterns = pattern_consts(p);
    let timed = |kind: Kind| {
        let name = format_ident!("{}", kind.name());
        let n_out = u(p
            .functions
            .iter()
            .find(|f| f.kind == kind)
            .map_or(0, |f| f.n_out));
        let out = out_ident(kind);
        let (xdot_param, xdot_arg) = if kind.reads_rate() {
            (
                quote!(xdot: &[f64],),
                quote!(xdot.try_into().map_err(|_| ::sinew::Error::WrongLength)?,),
            )
        } else {
            (quote!(), quote!())
        };
        quote! {
            fn #name(t: f64, x: &[f64], #xdot_param u: &[f64], c: &[f64], #out: &mut [f64]) -> Result<(), ::sinew::Error> {
                let out: &mut [f64; #n_out] = #out.try_into().map_err(|_| ::sinew::Error::WrongLength)?;
                *out = Self::#name(
                    t,
                    x.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                    #xdot_arg
                    u.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                    c.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                )?;
                Ok(())
            }
        }
    };
    let derivative_fns = [
        Kind::Jacobian,
        Kind::InputJacobian,
        Kind::Residual,
        Kind::ResidualJacobianX,
        Kind::ResidualJacobianXdot,
    ]
    .map(timed);
    let jacobians_impl = if p.has_derivatives() {
        quote! {
            impl ::sinew::Jacobians for #ty {
                const RESIDUAL_JACOBIAN_X_ROW_PTR: &'static [usize] = &Self::RESIDUAL_JACOBIAN_X_ROW_PTR;
                const RESIDUAL_JACOBIAN_X_COLS: &'static [usize] = &Self::RESIDUAL_JACOBIAN_X_COLS;
                const RESIDUAL_JACOBIAN_XDOT_ROW_PTR: &'static [usize] = &Self::RESIDUAL_JACOBIAN_XDOT_ROW_PTR;
                const RESIDUAL_JACOBIAN_XDOT_COLS: &'static [usize] = &Self::RESIDUAL_JACOBIAN_XDOT_COLS;
                #(#derivative_fns)*
            }

            impl ::sinew::StaticJacobians<#nx, #nu, #nc> for #ty {}
        }
    } else {
        quote!()
    };
    quote! {
        #[doc = #doc]
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
        #vis struct #ty;

        #[allow(clippy::approx_constant, clippy::excessive_precision, clippy::unreadable_literal, clippy::too_many_lines)]
        impl #ty {
            pub const NAME: &'static str = #name;
            pub const NQ: usize = #nq;
            pub const NX: usize = #nx;
            pub const NZ: usize = #nz;
            pub const NU: usize = #nu;
            pub const NP: usize = #np;
            pub const NC: usize = #nc;
            pub const NY: usize = #ny;
            pub const PARAMETERS: [&'static str; #np] = [#(#pnames),*];
            pub const DEFAULTS: [f64; #np] = [#(#defaults),*];
            pub const COORDINATES: [&'static str; #nq] = [#(#cnames),*];
            pub const OUTPUTS: [&'static str; #ny] = [#(#onames),*];
            pub const STATES: [&'static str; #nz] = [#(#znames),*];
            pub const INPUTS: [&'static str; #nu] = [#(#unames),*];
            pub const INPUT_DEFAULTS: [f64; #nu] = [#(#udefaults),*];
            /// The parameter constraints `check_parameters` tests, as declared.
            pub const CONSTRAINTS: [&'static str; #nk] = [#(#knames),*];
            /// [q; q̇; z] at the start of a simulation.
            pub const INITIAL_STATE: [f64; #nx] = [#(#init),*];
            #patterns
            #(#fns)*
            #batch
            #(#hyperbolic)*
            #atan2
        }

        impl ::sinew::StaticSystem<#nq, #nx, #nu, #np, #nc, #ny> for #ty {}

        #jacobians_impl

        impl ::sinew::System for #ty {
            const NAME: &'static str = #name;
            const NQ: usize = #nq;
            const NZ: usize = #nz;
            const NU: usize = #nu;
            const STATES: &'static [&'static str] = &Self::STATES;
            const INPUTS: &'static [&'static str] = &Self::INPUTS;
            const INPUT_DEFAULTS: &'static [f64] = &Self::INPUT_DEFAULTS;
            const NP: usize = #np;
            const NC: usize = #nc;
            const NY: usize = #ny;
            const COORDINATES: &'static [&'static str] = &Self::COORDINATES;
            const PARAMETERS: &'static [&'static str] = &Self::PARAMETERS;
            const OUTPUTS: &'static [&'static str] = &Self::OUTPUTS;
            const CONSTRAINTS: &'static [&'static str] = &Self::CONSTRAINTS;
            const DEFAULTS: &'static [f64] = &Self::DEFAULTS;
            const INITIAL_STATE: &'static [f64] = &Self::INITIAL_STATE;

            fn check_parameters(p: &[f64]) -> Result<(), ::sinew::Error> {
                Self::check_parameters(p.try_into().map_err(|_| ::sinew::Error::WrongLength)?)
            }
            fn prepare(p: &[f64], c: &mut [f64]) -> Result<(), ::sinew::Error> {
                let p: &[f64; #np] = p.try_into().map_err(|_| ::sinew::Error::WrongLength)?;
                Self::check_parameters(p)?;
                let out: &mut [f64; #nc] = c.try_into().map_err(|_| ::sinew::Error::WrongLength)?;
                *out = Self::prepare(p);
                Ok(())
            }
            fn mass_matrix(q: &[f64], c: &[f64], m: &mut [f64]) -> Result<(), ::sinew::Error> {
                let out: &mut [f64; #nqq] = m.try_into().map_err(|_| ::sinew::Error::WrongLength)?;
                *out = Self::mass_matrix(
                    q.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                    c.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                )?;
                Ok(())
            }
            fn forcing(x: &[f64], u: &[f64], c: &[f64], f: &mut [f64]) -> Result<(), ::sinew::Error> {
                let out: &mut [f64; #nq] = f.try_into().map_err(|_| ::sinew::Error::WrongLength)?;
                *out = Self::forcing(
                    x.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                    u.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                    c.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                )?;
                Ok(())
            }
            fn rhs(t: f64, x: &[f64], u: &[f64], c: &[f64], xdot: &mut [f64]) -> Result<(), ::sinew::Error> {
                let out: &mut [f64; #nx] = xdot.try_into().map_err(|_| ::sinew::Error::WrongLength)?;
                *out = Self::rhs(
                    t,
                    x.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                    u.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                    c.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                )?;
                Ok(())
            }
            fn energy(x: &[f64], c: &[f64]) -> Result<f64, ::sinew::Error> {
                Self::energy(
                    x.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                    c.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                )
            }
            fn outputs(x: &[f64], u: &[f64], c: &[f64], y: &mut [f64]) -> Result<(), ::sinew::Error> {
                let out: &mut [f64; #ny] = y.try_into().map_err(|_| ::sinew::Error::WrongLength)?;
                *out = Self::outputs(
                    x.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                    u.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                    c.try_into().map_err(|_| ::sinew::Error::WrongLength)?,
                )?;
                Ok(())
            }
        }
    }
}

/// The model's code as a pretty-printed file.
///
/// The kernel's impl block is the same text for every model but its type
/// name, so it is pretty-printed once per process (printing it is a good
/// part of the emit time); prettyplease prints top-level items one by one,
/// so the text equals that of [`tokens`] printed whole (tested).
pub fn emit(p: &Program) -> String {
    let ty = format_ident!("{}", type_name(&p.model_name));
    let mut text = format!(
        "// @generated by sinew {SINEW_VERSION} from {}. Do not edit.\n\n{}",
        p.source_file,
        unparse(model_tokens(p, &ty, &quote!(pub)))
    );
    if uses_kernel(p) {
        static KERNEL: std::sync::OnceLock<String> = std::sync::OnceLock::new();
        let block = KERNEL.get_or_init(|| {
            let kernel = crate::trig::kernel_tokens();
            unparse(quote!(impl SinewKernelType { #kernel }))
        });
        text.push_str(&block.replacen("SinewKernelType", &ty.to_string(), 1));
    }
    text
}

fn unparse(ts: TokenStream) -> String {
    match syn::parse2::<syn::File>(ts.clone()) {
        Ok(f) => prettyplease::unparse(&f),
        Err(e) => panic!("generated Rust does not parse ({e}): {ts}"),
    }
}

fn lit(v: f64) -> TokenStream {
    // As the C backend's `float_literal`: never expected, never a panic.
    if v.is_nan() {
        return quote!(f64::NAN);
    }
    if v.is_infinite() {
        return if v > 0.0 {
            quote!(f64::INFINITY)
        } else {
            quote!(f64::NEG_INFINITY)
        };
    }
    if v < 0.0 {
        let a = Literal::f64_unsuffixed(-v);
        quote!(-#a)
    } else {
        let a = Literal::f64_unsuffixed(v);
        quote!(#a)
    }
}

fn var(v: u32) -> Ident {
    format_ident!("t{}", v)
}

/// `name` as a parameter name, `_`-prefixed when the function reads none
/// of the inputs `pred` picks.
fn arg_name(used: &[Input], name: &str, pred: impl Fn(&Input) -> bool) -> Ident {
    if used.iter().any(pred) {
        format_ident!("{name}")
    } else {
        format_ident!("_{name}")
    }
}

/// `x`, `u` and `c` as a function's parameter names (see [`arg_name`]).
fn state_args(f: &Function) -> [Ident; 3] {
    let used = crate::optimize::inputs_used(f);
    [
        arg_name(&used, "x", |i| {
            matches!(i, Input::Coord(_) | Input::Speed(_) | Input::State(_))
        }),
        arg_name(&used, "u", |i| matches!(i, Input::U(_))),
        arg_name(&used, "c", |i| matches!(i, Input::Const(_))),
    ]
}

fn function(p: &Program, f: &Function) -> TokenStream {
    let u = Literal::usize_unsuffixed;
    let (nq, nx, np, nc, nu) = (u(p.nq), u(p.nx()), u(p.np), u(p.nc), u(p.nu));
    let nqq = u(p.nq * p.nq);
    let used = crate::optimize::inputs_used(f);
    let [x_arg, u_arg, c_arg] = state_args(f);
    let body = body(p, f);
    let doc = match f.kind {
        Kind::Prepare => " The parameter-only constants; compute once per parameter set.",
        Kind::MassMatrix => " M(q), row-major.",
        Kind::Forcing => " f(x, u), with M q̈ = f.",
        Kind::Rhs => {
            " ẋ = [q̇; M⁻¹ f; ż] for x = [q; q̇; z] and inputs u, by an unrolled LDLᵀ solve."
        }
        Kind::Energy => " T + V.",
        Kind::Outputs => " The named outputs.",
        Kind::CheckParameters => {
            " Whether `p` satisfies the model's parameter constraints ([`Self::CONSTRAINTS`])."
        }
        Kind::Jacobian => {
            " ∂ẋ/∂x, NX × NX row-major, exact: M⁻¹(∂f/∂x − (∂M/∂x) q̈) by the rhs's LDLᵀ."
        }
        Kind::InputJacobian => " ∂ẋ/∂u, NX × NU row-major.",
        Kind::Residual => " The implicit form r = [q̇ − v; M v̇ − f; ż − g] at x = [q; v; z] and ẋ.",
        Kind::ResidualJacobianX => {
            " ∂r/∂x: the structurally nonzero entries, in the order of [`Self::RESIDUAL_JACOBIAN_X_ROW_PTR`] and [`Self::RESIDUAL_JACOBIAN_X_COLS`] (CSR)."
        }
        Kind::ResidualJacobianXdot => {
            " ∂r/∂ẋ: the structurally nonzero entries, in the order of [`Self::RESIDUAL_JACOBIAN_XDOT_ROW_PTR`] and [`Self::RESIDUAL_JACOBIAN_XDOT_COLS`] (CSR)."
        }
    };
    match f.kind {
        Kind::Prepare => {
            let p_arg = arg_name(&used, "p", |i| matches!(i, Input::Param(_)));
            let mutc = if p.nc > 0 { quote!(mut) } else { quote!() };
            quote! {
                #[doc = #doc]
                #[inline]
                pub fn prepare(#p_arg: &[f64; #np]) -> [f64; #nc] {
                    let #mutc c: [f64; #nc] = [0.0; #nc];
                    #body
                    c
                }
            }
        }
        Kind::MassMatrix => {
            let q = arg_name(&used, "q", |i| matches!(i, Input::Coord(_)));
            quote! {
                #[doc = #doc]
                #[inline]
                pub fn mass_matrix(#q: &[f64; #nq], #c_arg: &[f64; #nc]) -> Result<[f64; #nqq], ::sinew::Error> {
                    let mut m: [f64; #nqq] = [0.0; #nqq];
                    #body
                    Ok(m)
                }
            }
        }
        Kind::Forcing => {
            quote! {
                #[doc = #doc]
                #[inline]
                pub fn forcing(#x_arg: &[f64; #nx], #u_arg: &[f64; #nu], #c_arg: &[f64; #nc]) -> Result<[f64; #nq], ::sinew::Error> {
                    let mut f: [f64; #nq] = [0.0; #nq];
                    #body
                    Ok(f)
                }
            }
        }
        Kind::Rhs => {
            quote! {
                #[doc = #doc]
                #[inline]
                pub fn rhs(_t: f64, #x_arg: &[f64; #nx], #u_arg: &[f64; #nu], #c_arg: &[f64; #nc]) -> Result<[f64; #nx], ::sinew::Error> {
                    let mut xdot: [f64; #nx] = [0.0; #nx];
                    #body
                    Ok(xdot)
                }
            }
        }
        Kind::Energy => {
            quote! {
                #[doc = #doc]
                #[inline]
                pub fn energy(#x_arg: &[f64; #nx], #c_arg: &[f64; #nc]) -> Result<f64, ::sinew::Error> {
                    let mut energy: [f64; 1] = [0.0; 1];
                    #body
                    Ok(energy[0])
                }
            }
        }
        Kind::Outputs => {
            let ny = u(p.ny);
            let muty = if p.ny > 0 { quote!(mut) } else { quote!() };
            quote! {
                #[doc = #doc]
                #[inline]
                pub fn outputs(#x_arg: &[f64; #nx], #u_arg: &[f64; #nu], #c_arg: &[f64; #nc]) -> Result<[f64; #ny], ::sinew::Error> {
                    let #muty y: [f64; #ny] = [0.0; #ny];
                    #body
                    Ok(y)
                }
            }
        }
        Kind::CheckParameters => {
            let p_arg = arg_name(&used, "p", |i| matches!(i, Input::Param(_)));
            quote! {
                #[doc = #doc]
                #[inline]
                pub fn check_parameters(#p_arg: &[f64; #np]) -> Result<(), ::sinew::Error> {
                    #body
                    Ok(())
                }
            }
        }
        Kind::Jacobian
        | Kind::InputJacobian
        | Kind::Residual
        | Kind::ResidualJacobianX
        | Kind::ResidualJacobianXdot => {
            let name = format_ident!("{}", f.kind.name());
            let out = out_ident(f.kind);
            let n_out = u(f.n_out);
            let mutout = if f.n_out > 0 { quote!(mut) } else { quote!() };
            let xdot = if f.kind.reads_rate() {
                let a = arg_name(&used, "xdot", |i| matches!(i, Input::Rate(_)));
                quote!(#a: &[f64; #nx],)
            } else {
                quote!()
            };
            quote! {
                #[doc = #doc]
                #[inline]
                pub fn #name(_t: f64, #x_arg: &[f64; #nx], #xdot #u_arg: &[f64; #nu], #c_arg: &[f64; #nc]) -> Result<[f64; #n_out], ::sinew::Error> {
                    let #mutout #out: [f64; #n_out] = [0.0; #n_out];
                    #body
                    Ok(#out)
                }
            }
        }
    }
}

/// The CSR pattern constants of the sparse functions.
fn pattern_consts(p: &Program) -> TokenStream {
    let u = Literal::usize_unsuffixed;
    let mut ts = TokenStream::new();
    for f in &p.functions {
        let Some(pat) = f.pattern.as_ref().filter(|pat| !pat.dense) else {
            continue;
        };
        let up = f.kind.name().to_ascii_uppercase();
        let ptr_name = format_ident!("{up}_ROW_PTR");
        let cols_name = format_ident!("{up}_COLS");
        let ptr = pat.row_pointers();
        let np = u(ptr.len());
        let ptr = ptr.into_iter().map(u);
        let nnz = u(pat.entries.len());
        let cols = pat.entries.iter().map(|&(_, j)| u(j as usize));
        let doc = format!(
            " CSR row pointers of `{}`: row i's entries are `ptr[i]..ptr[i + 1]`.",
            f.kind.name()
        );
        let doc_cols = format!(" The column of each entry `{}` stores.", f.kind.name());
        ts.extend(quote! {
            #[doc = #doc]
            pub const #ptr_name: [usize; #np] = [#(#ptr),*];
            #[doc = #doc_cols]
            pub const #cols_name: [usize; #nnz] = [#(#cols),*];
        });
    }
    ts
}

fn out_ident(kind: Kind) -> Ident {
    Ident::new(
        match kind {
            Kind::Prepare => "c",
            Kind::MassMatrix => "m",
            Kind::Forcing => "f",
            Kind::Rhs => "xdot",
            Kind::Energy => "energy",
            Kind::CheckParameters => "p",
            Kind::Outputs => "y",
            Kind::Jacobian => "j",
            Kind::InputJacobian => "b",
            Kind::Residual => "r",
            Kind::ResidualJacobianX => "dr_dx",
            Kind::ResidualJacobianXdot => "dr_dxdot",
        },
        Span::call_site(),
    )
}

fn body(p: &Program, f: &Function) -> TokenStream {
    let mut b = RustBody {
        p,
        kind: f.kind,
        out: out_ident(f.kind),
        ts: TokenStream::new(),
    };
    walk(p, f, &mut b);
    b.ts
}

/// The Rust spelling of each statement, as tokens.
struct RustBody<'a> {
    p: &'a Program,
    kind: Kind,
    out: Ident,
    ts: TokenStream,
}

impl StatementBackend for RustBody<'_> {
    fn bind(&mut self, v: u32, value: &Expr) {
        let (v, e) = (var(v), expr(self.p, At::one(self.kind), value));
        self.ts.extend(quote!(let #v = #e;));
    }

    fn sin_cos(&mut self, sin: u32, cos: u32, arg: &Expr) {
        let (s, c) = (var(sin), var(cos));
        self.ts.extend(if self.p.trig == Trig::Kernel {
            let a = expr(self.p, At::one(self.kind), arg);
            quote!(let [(#s, #c)] = Self::sincos([#a]);)
        } else {
            let a = receiver(self.p, At::one(self.kind), arg);
            quote!(let (#s, #c) = #a.sin_cos();)
        });
    }

    fn sin_cos_pair(&mut self, [(s0, c0, a0), (s1, c1, a1)]: [(u32, u32, &Expr); 2]) {
        let (s0, c0, s1, c1) = (var(s0), var(c0), var(s1), var(c1));
        let (a0, a1) = (
            expr(self.p, At::one(self.kind), a0),
            expr(self.p, At::one(self.kind), a1),
        );
        self.ts
            .extend(quote!(let [(#s0, #c0), (#s1, #c1)] = Self::sincos([#a0, #a1]);));
    }

    fn store(&mut self, slot: u32, value: &Expr) {
        let e = expr(self.p, At::one(self.kind), value);
        let i = Literal::usize_unsuffixed(slot as usize);
        let out = &self.out;
        self.ts.extend(quote!(#out[#i] = #e;));
    }

    fn require_pivot(&mut self, value: &Expr, scale: Option<&Expr>, code: i32) {
        let v = receiver(self.p, At::one(self.kind), value);
        let err = error(code);
        self.ts.extend(match scale {
            Some(sc) => {
                let sc = expr(self.p, At::one(self.kind), sc);
                let tol = lit(PIVOT_TOLERANCE);
                quote! {
                    if #v <= #tol * f64::abs(#sc) || #v.is_nan() {
                        return Err(#err);
                    }
                }
            }
            None => quote! {
                if #v <= 0.0 || #v.is_nan() {
                    return Err(#err);
                }
            },
        });
    }

    fn require_condition(&mut self, value: &Expr, test: Test, scale: Option<&Expr>, index: u32) {
        let v = expr(self.p, At::one(self.kind), value);
        let i = Literal::usize_unsuffixed(index as usize);
        let failed = match test {
            Test::Positive => quote!(v <= 0.0),
            Test::NonNegative => quote!(v < 0.0),
            Test::Zero => {
                let tol = lit(ZERO_TOLERANCE);
                let s = scale.map_or(quote!(1.0), |s| {
                    let s = expr(self.p, At::one(self.kind), s);
                    quote!(f64::max(1.0, f64::abs(#s)))
                });
                quote!(f64::abs(v) > #tol * #s)
            }
        };
        self.ts.extend(quote! {
            let v: f64 = #v;
            if #failed || v.is_nan() {
                return Err(::sinew::Error::InvalidParameters {
                    constraint: Self::CONSTRAINTS[#i],
                });
            }
        });
    }

    fn require_finite_outputs(&mut self, n_out: usize, code: i32) {
        if n_out == 0 {
            return;
        }
        let err = error(code);
        let out = &self.out;
        self.ts.extend(quote! {
            if !#out.iter().all(|v| v.is_finite()) {
                return Err(#err);
            }
        });
    }
}

fn error(code: i32) -> TokenStream {
    match code {
        CODE_SINGULAR => quote!(::sinew::Error::SingularMassMatrix),
        CODE_NON_FINITE => quote!(::sinew::Error::NonFinite),
        _ => quote!(::sinew::Error::NonFinite),
    }
}

// Precedence: 1 sum, 2 product, 3 unary, 6 method receiver / atom.
fn prec(e: &Expr) -> u8 {
    match e {
        Expr::Sum(_) => 1,
        Expr::Mul(_) | Expr::Div(..) => 2,
        Expr::Neg(_) => 3,
        Expr::Lit(v) if *v < 0.0 => 3,
        Expr::Select(..) => 0,
        _ => 6,
    }
}

/// `e` as the receiver of a method call: a literal gets its type, which
/// rustc cannot infer for `(-0.25).atan2(x)`.
fn receiver(p: &Program, at: At, e: &Expr) -> TokenStream {
    match e {
        Expr::Lit(v) if !v.is_finite() => {
            let l = lit(*v);
            quote!((#l))
        }
        Expr::Lit(v) if *v < 0.0 => {
            let a = Literal::f64_suffixed(-v);
            quote!((-#a))
        }
        Expr::Lit(v) => {
            let a = Literal::f64_suffixed(*v);
            quote!(#a)
        }
        _ => wrap(p, at, e, 6),
    }
}

fn wrap(p: &Program, at: At, e: &Expr, min: u8) -> TokenStream {
    let t = expr(p, at, e);
    if prec(e) < min { quote!((#t)) } else { t }
}

fn input(p: &Program, at: At, i: Input) -> TokenStream {
    let state = at.kind != Kind::MassMatrix;
    let (name, k) = match i {
        Input::Coord(k) if state => ("x", k as usize),
        Input::Coord(k) => ("q", k as usize),
        Input::Speed(k) => ("x", p.nq + k as usize),
        Input::State(k) => ("x", 2 * p.nq + k as usize),
        Input::U(k) => ("u", k as usize),
        Input::Rate(k) => ("xdot", k as usize),
        Input::Const(k) => ("c", k as usize),
        Input::Param(k) => ("p", k as usize),
    };
    let name = Ident::new(name, Span::call_site());
    let k = Literal::usize_unsuffixed(k);
    // Over the lanes, the states and inputs are arrays of lanes.
    if at.lanes && !matches!(i, Input::Const(_) | Input::Param(_)) {
        quote!(#name[#k][l])
    } else {
        quote!(#name[#k])
    }
}

fn expr(p: &Program, at: At, e: &Expr) -> TokenStream {
    match e {
        Expr::Input(i) => input(p, at, *i),
        Expr::Var(v) if at.lanes => {
            let v = var(*v);
            quote!(#v[l])
        }
        Expr::Var(v) => {
            let v = var(*v);
            quote!(#v)
        }
        Expr::Lit(v) => lit(*v),
        Expr::Sum(ts) => {
            let mut out = TokenStream::new();
            for (i, (neg, t)) in ts.iter().enumerate() {
                out.extend(match (i, neg) {
                    (0, false) => wrap(p, at, t, 1),
                    (0, true) => {
                        let x = wrap(p, at, t, 3);
                        quote!(-#x)
                    }
                    (_, false) => {
                        let x = wrap(p, at, t, 1);
                        quote!(+ #x)
                    }
                    (_, true) => {
                        let x = wrap(p, at, t, 2);
                        quote!(- #x)
                    }
                });
            }
            out
        }
        Expr::Neg(a) => {
            let x = wrap(p, at, a, 6);
            quote!(-#x)
        }
        Expr::Mul(fs) => {
            let parts: Vec<TokenStream> = fs
                .iter()
                .enumerate()
                .map(|(i, f)| wrap(p, at, f, if i == 0 { 2 } else { 3 }))
                .collect();
            let mut out = TokenStream::new();
            for (i, part) in parts.into_iter().enumerate() {
                if i > 0 {
                    out.extend(quote!(*));
                }
                out.extend(part);
            }
            out
        }
        Expr::Div(a, b) => {
            let (a, b) = (wrap(p, at, a, 2), wrap(p, at, b, 3));
            quote!(#a / #b)
        }
        Expr::Sqrt(a) => {
            let a = receiver(p, at, a);
            quote!(#a.sqrt())
        }
        Expr::Call(f @ (Func::Tanh | Func::Sinh | Func::Cosh), a) => {
            // From expm1 and exp (trig/hyperbolic.rs), as the tape and the C.
            let a = expr(p, at, a);
            let m = Ident::new(rust_method(*f), Span::call_site());
            quote!(Self::#m(#a))
        }
        Expr::Call(f, a) => {
            let a = receiver(p, at, a);
            let m = Ident::new(rust_method(*f), Span::call_site());
            quote!(#a.#m())
        }
        Expr::Atan2(y, x) => {
            // The kernel of trig/atan2.rs, as the tape and the C.
            let (y, x) = (expr(p, at, y), expr(p, at, x));
            quote!(Self::atan2(#y, #x))
        }
        Expr::Powf(b, x) => {
            let (b, x) = (receiver(p, at, b), expr(p, at, x));
            quote!(#b.powf(#x))
        }
        Expr::Select(c, a, b) => {
            let (c, a, b) = (wrap(p, at, c, 2), expr(p, at, a), expr(p, at, b));
            quote!(if #c > 0.0 { #a } else { #b })
        }
    }
}

fn rust_method(f: Func) -> &'static str {
    match f {
        Func::Sin => "sin",
        Func::Cos => "cos",
        Func::Tan => "tan",
        Func::Asin => "asin",
        Func::Acos => "acos",
        Func::Atan => "atan",
        Func::Exp => "exp",
        Func::Ln => "ln",
        Func::Abs => "abs",
        Func::Sinh => "sinh",
        Func::Cosh => "cosh",
        Func::Tanh => "tanh",
        Func::Floor => "floor",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_file_is_the_tokens_printed_whole() {
        let src = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../examples/models/sphere_muscle.rs"
        ))
        .unwrap();
        let model = crate::parse_model(&src, "m.rs").unwrap();
        let p = Program::build(&model);
        let whole = unparse(tokens(&p));
        let file = emit(&p);
        assert_eq!(file.split_once("\n\n").unwrap().1, whole);
        assert!(whole.contains("fn sincos<const L: usize>"));
    }
}
