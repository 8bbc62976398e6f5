/* SPDX-License-Identifier: MIT */
/* Result<T, E>: protocol's own copy, so the wire format links nothing of ours. */
#pragma once

#include <utility>
#include <variant>

namespace facewire::protocol {

template<typename E>
struct Unexpected {
	E error;
};

template<typename E>
Unexpected<E> unexpected(E e) { return { std::move(e) }; }

template<typename T, typename E>
class [[nodiscard]] Result
{
public:
	Result(T value) : v_(std::in_place_index<0>, std::move(value)) {}
	Result(Unexpected<E> e) : v_(std::in_place_index<1>, std::move(e.error)) {}

	bool ok() const { return v_.index() == 0; }
	explicit operator bool() const { return ok(); }

	/* Only valid when ok(); checked by std::get. */
	T &value() & { return std::get<0>(v_); }
	const T &value() const & { return std::get<0>(v_); }
	T &&value() && { return std::get<0>(std::move(v_)); }
	T &operator*() & { return value(); }
	const T &operator*() const & { return value(); }
	T *operator->() { return &value(); }
	const T *operator->() const { return &value(); }

	/* Only valid when !ok(). */
	const E &error() const { return std::get<1>(v_); }

private:
	std::variant<T, E> v_;
};

} /* namespace facewire::protocol */
