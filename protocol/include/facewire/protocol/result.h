/* SPDX-License-Identifier: MIT */
/* The protocol's result type: common's header-only Result<T, E>, named in this namespace. */
#pragma once

#include "facewire/common/result.h"

namespace facewire::protocol {

using common::Result;
using common::Unexpected;
using common::unexpected;

} /* namespace facewire::protocol */
