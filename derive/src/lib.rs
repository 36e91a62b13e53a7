//! `#[derive(FromJson)]` and `#[derive(ToJson)]`: ensemble-racer's types read from and written to
//! JSON by the crate's own `json` module, which keeps every type's reader and writer one small,
//! non-generic function (serde's derives compiled a visitor per type and per format, most of the
//! wasm module's serde code).
//!
//! What they accept, spelt as serde spells it so that the files keep their shape:
//! - on a struct with named fields: `#[json(default)]` (a field left out takes the struct's
//!   `Default`), `#[json(deny_unknown_fields)]`, `#[json(rename_all = "camelCase")]`;
//! - on a field: `#[json(default)]`, `#[json(skip)]` (not written; read as its `Default`),
//!   `#[json(flatten)]` (its fields written into this object; write only),
//!   `#[json(skip_serializing_if = "path")]`;
//! - on an enum of unit variants: `#[json(rename_all = "lowercase")]`, and on a variant
//!   `#[json(alias = "Name")]`, another spelling it is read from;
//! - on an enum of one-field variants: `#[json(tag = "kind", rename_all = "lowercase")]`, the
//!   variant's name under `kind` beside the fields of its value.
//!
//! The generated code names `crate::json`: these derives serve the one crate.

use proc_macro::TokenStream;
use proc_macro2::TokenStream as Tokens;
use quote::quote;
use syn::{parse_macro_input, Data, DeriveInput, Fields, LitStr};

#[derive(Default)]
struct Container {
    default: bool,
    deny_unknown_fields: bool,
    rename_all: Option<String>,
    tag: Option<String>,
}

#[derive(Default)]
struct FieldAttrs {
    default: bool,
    skip: bool,
    flatten: bool,
    skip_if: Option<syn::ExprPath>,
    alias: Vec<String>,
}

fn container(input: &DeriveInput) -> syn::Result<Container> {
    let mut c = Container::default();
    for attr in input.attrs.iter().filter(|a| a.path().is_ident("json")) {
        attr.parse_nested_meta(|meta| {
            if meta.path.is_ident("default") {
                c.default = true;
            } else if meta.path.is_ident("deny_unknown_fields") {
                c.deny_unknown_fields = true;
            } else if meta.path.is_ident("rename_all") {
                c.rename_all = Some(meta.value()?.parse::<LitStr>()?.value());
            } else if meta.path.is_ident("tag") {
                c.tag = Some(meta.value()?.parse::<LitStr>()?.value());
            } else {
                return Err(meta.error("unknown json attribute"));
            }
            Ok(())
        })?;
    }
    Ok(c)
}

fn field_attrs(attrs: &[syn::Attribute]) -> syn::Result<FieldAttrs> {
    let mut f = FieldAttrs::default();
    for attr in attrs.iter().filter(|a| a.path().is_ident("json")) {
        attr.parse_nested_meta(|meta| {
            if meta.path.is_ident("default") {
                f.default = true;
            } else if meta.path.is_ident("skip") {
                f.skip = true;
            } else if meta.path.is_ident("flatten") {
                f.flatten = true;
            } else if meta.path.is_ident("skip_serializing_if") {
                f.skip_if = Some(meta.value()?.parse::<LitStr>()?.parse()?);
            } else if meta.path.is_ident("alias") {
                f.alias.push(meta.value()?.parse::<LitStr>()?.value());
            } else {
                return Err(meta.error("unknown json attribute"));
            }
            Ok(())
        })?;
    }
    Ok(f)
}

/// A Rust name as the file spells it under `rename_all` (serde's rules for the two used here).
fn renamed(name: &str, rule: Option<&str>) -> syn::Result<String> {
    Ok(match rule {
        None => name.to_string(),
        Some("lowercase") => name.to_lowercase(),
        Some("camelCase") => {
            let mut out = String::new();
            let mut upper = false;
            for ch in name.chars() {
                if ch == '_' {
                    upper = true;
                } else if upper {
                    out.extend(ch.to_uppercase());
                    upper = false;
                } else {
                    out.push(ch);
                }
            }
            out
        }
        Some(other) => {
            return Err(syn::Error::new(
                proc_macro2::Span::call_site(),
                format!("rename_all = \"{other}\" is not supported"),
            ))
        }
    })
}

struct Field {
    ident: syn::Ident,
    ty: syn::Type,
    name: String,
    attrs: FieldAttrs,
}

fn named_fields(input: &DeriveInput, c: &Container) -> syn::Result<Vec<Field>> {
    let Data::Struct(data) = &input.data else {
        unreachable!("called for structs only")
    };
    let Fields::Named(named) = &data.fields else {
        return Err(syn::Error::new_spanned(
            &input.ident,
            "only structs with named fields",
        ));
    };
    named
        .named
        .iter()
        .map(|f| {
            let ident = f.ident.clone().expect("named");
            Ok(Field {
                name: renamed(&ident.to_string(), c.rename_all.as_deref())?,
                ident,
                ty: f.ty.clone(),
                attrs: field_attrs(&f.attrs)?,
            })
        })
        .collect()
}

struct Variant {
    ident: syn::Ident,
    /// The name it is written as.
    main: String,
    /// Every name it is read from.
    names: Vec<String>,
    /// The type of a one-field variant's value; `None` for a unit variant.
    value: Option<syn::Type>,
}

fn variants(input: &DeriveInput, c: &Container) -> syn::Result<Vec<Variant>> {
    let Data::Enum(data) = &input.data else {
        unreachable!("called for enums only")
    };
    data.variants
        .iter()
        .map(|v| {
            let attrs = field_attrs(&v.attrs)?;
            let main = renamed(&v.ident.to_string(), c.rename_all.as_deref())?;
            // serde lists a variant's spellings (its name and its aliases) sorted.
            let mut names = attrs.alias.clone();
            names.push(main.clone());
            names.sort();
            names.dedup();
            let value = match &v.fields {
                Fields::Unit => None,
                Fields::Unnamed(u) if u.unnamed.len() == 1 => Some(u.unnamed[0].ty.clone()),
                _ => {
                    return Err(syn::Error::new_spanned(
                        &v.ident,
                        "only unit variants or variants of one unnamed field",
                    ))
                }
            };
            if value.is_some() != c.tag.is_some() {
                return Err(syn::Error::new_spanned(
                    &v.ident,
                    "unit variants untagged, one-field variants with #[json(tag = \"…\")]",
                ));
            }
            Ok(Variant {
                ident: v.ident.clone(),
                main,
                names,
                value,
            })
        })
        .collect()
}

/// Reads a value of the type from JSON, naming the path of the field a failure is in.
#[proc_macro_derive(FromJson, attributes(json))]
pub fn derive_from_json(input: TokenStream) -> TokenStream {
    let input = parse_macro_input!(input as DeriveInput);
    from_json(&input)
        .unwrap_or_else(syn::Error::into_compile_error)
        .into()
}

/// Writes the type as JSON (text or a `serde_json::Value`).
#[proc_macro_derive(ToJson, attributes(json))]
pub fn derive_to_json(input: TokenStream) -> TokenStream {
    let input = parse_macro_input!(input as DeriveInput);
    to_json(&input)
        .unwrap_or_else(syn::Error::into_compile_error)
        .into()
}

fn from_json(input: &DeriveInput) -> syn::Result<Tokens> {
    let c = container(input)?;
    let ident = &input.ident;
    let (impl_g, ty_g, where_g) = input.generics.split_for_impl();
    let body = match &input.data {
        Data::Struct(_) => {
            let fields = named_fields(input, &c)?;
            let read: Vec<&Field> = fields.iter().filter(|f| !f.attrs.skip).collect();
            let names = read.iter().map(|f| &f.name);
            let slots: Vec<syn::Ident> = (0..read.len())
                .map(|i| quote::format_ident!("__field{i}"))
                .collect();
            let types = read.iter().map(|f| &f.ty);
            let index = 0..read.len();
            let expecting = format!("struct {ident}");
            let deny = c.deny_unknown_fields;
            let default = c.default.then(|| {
                quote! { let __default: Self = ::core::default::Default::default(); }
            });
            let values = fields.iter().map(|f| {
                let id = &f.ident;
                if f.attrs.skip {
                    return quote! { #id: ::core::default::Default::default() };
                }
                let slot = &slots[read.iter().position(|r| r.ident == f.ident).expect("read")];
                let name = &f.name;
                let missing = if f.attrs.default {
                    quote! { ::core::default::Default::default() }
                } else if c.default {
                    quote! { __default.#id }
                } else {
                    quote! { __at.missing(#name)? }
                };
                quote! {
                    #id: match #slot {
                        ::core::option::Option::Some(v) => v,
                        ::core::option::Option::None => #missing,
                    }
                }
            });
            quote! {
                const FIELDS: &[&str] = &[#(#names),*];
                #(let mut #slots: ::core::option::Option<#types> = ::core::option::Option::None;)*
                __at.object(#expecting, FIELDS, #deny, &mut |__i, __v| {
                    match __i {
                        #(#index => #slots = ::core::option::Option::Some(__v.read()?),)*
                        _ => {}
                    }
                    ::core::result::Result::Ok(())
                })?;
                #default
                ::core::result::Result::Ok(Self { #(#values),* })
            }
        }
        Data::Enum(_) => {
            let vs = variants(input, &c)?;
            let names = vs.iter().flat_map(|v| v.names.iter());
            let mut arms = Vec::new();
            let mut at = 0usize;
            for v in &vs {
                let indices = at..at + v.names.len();
                at += v.names.len();
                let id = &v.ident;
                arms.push(match &v.value {
                    None => quote! { #(#indices)|* => Self::#id, },
                    Some(_) => quote! {
                        #(#indices)|* => Self::#id(__at.tagged_value(__content)?),
                    },
                });
            }
            match &c.tag {
                None => quote! {
                    const VARIANTS: &[&str] = &[#(#names),*];
                    ::core::result::Result::Ok(match __at.unit_variant(VARIANTS)? {
                        #(#arms)*
                        _ => unreachable!("an index into VARIANTS"),
                    })
                },
                Some(tag) => {
                    let expecting = format!("internally tagged enum {ident}");
                    quote! {
                        const VARIANTS: &[&str] = &[#(#names),*];
                        let (__i, __content) = __at.tagged(#expecting, #tag, VARIANTS)?;
                        ::core::result::Result::Ok(match __i {
                            #(#arms)*
                            _ => unreachable!("an index into VARIANTS"),
                        })
                    }
                }
            }
        }
        Data::Union(_) => return Err(syn::Error::new_spanned(ident, "unions are not read")),
    };
    Ok(quote! {
        impl #impl_g crate::json::FromJson for #ident #ty_g #where_g {
            fn read(__at: crate::json::At<'_>) -> ::core::result::Result<Self, crate::json::ReadError> {
                #body
            }
        }
    })
}

fn to_json(input: &DeriveInput) -> syn::Result<Tokens> {
    let c = container(input)?;
    let ident = &input.ident;
    let (impl_g, ty_g, where_g) = input.generics.split_for_impl();
    Ok(match &input.data {
        Data::Struct(_) => {
            let fields = named_fields(input, &c)?;
            let writes = fields.iter().filter(|f| !f.attrs.skip).map(|f| {
                let id = &f.ident;
                let name = &f.name;
                let write = if f.attrs.flatten {
                    quote! { crate::json::ToJsonFields::write_fields(&self.#id, __w); }
                } else {
                    quote! {
                        __w.key(#name);
                        crate::json::ToJson::write(&self.#id, __w);
                    }
                };
                match &f.attrs.skip_if {
                    Some(skip) => quote! { if !#skip(&self.#id) { #write } },
                    None => write,
                }
            });
            quote! {
                impl #impl_g crate::json::ToJson for #ident #ty_g #where_g {
                    fn write(&self, __w: &mut crate::json::Writer) {
                        __w.begin_object();
                        crate::json::ToJsonFields::write_fields(self, __w);
                        __w.end_object();
                    }
                }
                impl #impl_g crate::json::ToJsonFields for #ident #ty_g #where_g {
                    fn write_fields(&self, __w: &mut crate::json::Writer) {
                        #(#writes)*
                    }
                }
            }
        }
        Data::Enum(_) => {
            let vs = variants(input, &c)?;
            let arms = vs.iter().map(|v| {
                let id = &v.ident;
                let name = &v.main;
                match &v.value {
                    None => quote! { Self::#id => __w.str(#name), },
                    Some(_) => quote! {
                        Self::#id(__value) => {
                            __w.str(#name);
                            crate::json::ToJsonFields::write_fields(__value, __w);
                        }
                    },
                }
            });
            let body = match &c.tag {
                None => quote! { match self { #(#arms)* } },
                Some(tag) => quote! {
                    __w.begin_object();
                    __w.key(#tag);
                    match self { #(#arms)* }
                    __w.end_object();
                },
            };
            quote! {
                impl #impl_g crate::json::ToJson for #ident #ty_g #where_g {
                    fn write(&self, __w: &mut crate::json::Writer) {
                        #body
                    }
                }
            }
        }
        Data::Union(_) => return Err(syn::Error::new_spanned(ident, "unions are not written")),
    })
}
