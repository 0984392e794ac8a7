//! [`variables!`](crate::variables): one declaration per variable.

/// One declaration per variable: the struct of value references and the table built in
/// declaration order (value reference order), from a single list.
///
/// ```
/// use model_description::{variables, Var, Vr};
/// variables! {
///     /// The variables of a tiny model.
///     pub struct Vrs in t {
///         let par = |n: &str| Var::real(n).parameter();
///         /// A gain.
///         pub k: Vr = t.add(par("k").start(2.0));
///         pub x: Vr = t.add(Var::real("x").output().start(0.0));
///     }
/// }
/// let (table, vrs) = Vrs::table();
/// assert_eq!(table.get(vrs.x).unwrap().name, "x");
/// ```
///
/// Lines `pub name: Type = expr;` declare a variable (or a group: any type the expression
/// returns, e.g. a struct of several); lines `let ...;` are helpers (closures, lists of value
/// references declared so far). The table is `t` (the name after `in`) in every expression.
#[macro_export]
macro_rules! variables {
    ($(#[$sm:meta])* $vis:vis struct $name:ident in $t:ident { $($body:tt)* }) => {
        $crate::variables!(@munch ($(#[$sm])* $vis $name $t) [] [] $($body)*);
    };
    (@munch $h:tt [$($f:tt)*] [$($s:tt)*] $(#[$m:meta])* pub $field:ident : $ty:ty = $e:expr; $($rest:tt)*) => {
        $crate::variables!(@munch $h [$($f)* $(#[$m])* $field: $ty,] [$($s)* let $field: $ty = $e;] $($rest)*);
    };
    (@munch $h:tt [$($f:tt)*] [$($s:tt)*] let $p:ident : $ty:ty = $e:expr; $($rest:tt)*) => {
        $crate::variables!(@munch $h [$($f)*] [$($s)* let $p: $ty = $e;] $($rest)*);
    };
    (@munch $h:tt [$($f:tt)*] [$($s:tt)*] let $p:pat = $e:expr; $($rest:tt)*) => {
        $crate::variables!(@munch $h [$($f)*] [$($s)* let $p = $e;] $($rest)*);
    };
    (@munch ($(#[$sm:meta])* $vis:vis $name:ident $t:ident) [$($(#[$m:meta])* $field:ident : $ty:ty,)*] [$($s:tt)*]) => {
        $(#[$sm])*
        #[derive(Clone, Debug)]
        $vis struct $name {
            $($(#[$m])* pub $field: $ty,)*
        }

        impl $name {
            /// The variable table and the value references, in declaration order.
            pub fn table() -> ($crate::Table, $name) {
                #[allow(unused_mut)] // a model whose variables are all groups added by functions
                let mut $t = $crate::Table::new();
                $($s)*
                ($t, $name { $($field),* })
            }
        }
    };
}
