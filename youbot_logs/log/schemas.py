"""``ros2msg`` schemas: the .msg texts of ROS 2 **Jazzy** and their full concatenated definitions.

The full definition of a type is built the way rosbag2 (``LocalMessageDefinitionSource``) builds
it: the type's own .msg text, then for each dependency (depth first, the dependencies of every
message in sorted order, each type once) a newline, a line of 80 ``=``, ``MSG: pkg/Type`` and the
dependency's text. Comments are kept, as rosbag2 keeps them.

Jazzy vs Humble: the only difference for these types is the ``ARROW_STRIP`` constant of
``visualization_msgs/Marker`` (both already carry the texture / mesh-file fields), so the wire
format is identical and the files decode with either distro's tools.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from types import MappingProxyType

from youbot_logs.errors import LogError

DISTRO = "jazzy"
SEPARATOR = "=" * 80

_MSG: dict[str, str] = {}

_MSG["builtin_interfaces/Time"] = """\
# This message communicates ROS Time defined here:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 1e9), to be added to the seconds component.
# e.g.
# The time -1.7 seconds is represented as {sec: -2, nanosec: 3e8}
# The time 1.7 seconds is represented as {sec: 1, nanosec: 7e8}
uint32 nanosec
"""

_MSG["builtin_interfaces/Duration"] = """\
# Duration defines a period between two time points.
# Messages of this datatype are of ROS Time following this design:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 1e9), to be added to the seconds component.
# e.g.
# The duration -1.7 seconds is represented as {sec: -2, nanosec: 3e8}
# The duration 1.7 seconds is represented as {sec: 1, nanosec: 7e8}
uint32 nanosec
"""

_MSG["std_msgs/Header"] = """\
# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id
"""

_MSG["std_msgs/String"] = """\
# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

string data
"""

_MSG["std_msgs/ColorRGBA"] = """\
float32 r
float32 g
float32 b
float32 a
"""

_MSG["geometry_msgs/Point"] = """\
# This contains the position of a point in free space
float64 x
float64 y
float64 z
"""

_MSG["geometry_msgs/Quaternion"] = """\
# This represents an orientation in free space in quaternion form.

float64 x 0
float64 y 0
float64 z 0
float64 w 1
"""

_MSG["geometry_msgs/Pose"] = """\
# A representation of pose in free space, composed of position and orientation.

Point position
Quaternion orientation
"""

_MSG["geometry_msgs/PoseStamped"] = """\
# A Pose with reference coordinate frame and timestamp

std_msgs/Header header
Pose pose
"""

_MSG["geometry_msgs/Vector3"] = """\
# This represents a vector in free space.

# This is semantically different than a point.
# A vector is always anchored at the origin.
# When a transform is applied to a vector, only the rotational component is applied.

float64 x
float64 y
float64 z
"""

_MSG["geometry_msgs/Twist"] = """\
# This expresses velocity in free space broken into its linear and angular parts.

Vector3  linear
Vector3  angular
"""

_MSG["geometry_msgs/TwistStamped"] = """\
# A twist with reference coordinate frame and timestamp

std_msgs/Header header
Twist twist
"""

_MSG["geometry_msgs/PoseWithCovariance"] = """\
# This represents a pose in free space with uncertainty.

Pose pose

# Row-major representation of the 6x6 covariance matrix
# The orientation parameters use a fixed-axis representation.
# In order, the parameters are:
# (x, y, z, rotation about X axis, rotation about Y axis, rotation about Z axis)
float64[36] covariance
"""

_MSG["geometry_msgs/PoseWithCovarianceStamped"] = """\
# This expresses an estimated pose with a reference coordinate frame and timestamp

std_msgs/Header header
PoseWithCovariance pose
"""

_MSG["geometry_msgs/TwistWithCovariance"] = """\
# This expresses velocity in free space with uncertainty.

Twist twist

# Row-major representation of the 6x6 covariance matrix
# The orientation parameters use a fixed-axis representation.
# In order, the parameters are:
# (x, y, z, rotation about X axis, rotation about Y axis, rotation about Z axis)
float64[36] covariance
"""

_MSG["nav_msgs/Odometry"] = """\
# This represents an estimate of a position and velocity in free space.
# The pose in this message should be specified in the coordinate frame given by header.frame_id
# The twist in this message should be specified in the coordinate frame given by the child_frame_id

# Includes the frame id of the pose parent.
std_msgs/Header header

# Frame id the pose points to. The twist is in this coordinate frame.
string child_frame_id

# Estimated pose that is typically relative to a fixed world frame.
geometry_msgs/PoseWithCovariance pose

# Estimated linear and angular velocity relative to child_frame_id.
geometry_msgs/TwistWithCovariance twist
"""

_MSG["geometry_msgs/Transform"] = """\
# This represents the transform between two coordinate frames in free space.

Vector3 translation
Quaternion rotation
"""

_MSG["geometry_msgs/TransformStamped"] = """\
# This expresses a transform from coordinate frame header.frame_id
# to the coordinate frame child_frame_id at the time of header.stamp
#
# This message is mostly used by the
# <a href="https://index.ros.org/p/tf2/">tf2</a> package.
# See its documentation for more information.
#
# The child_frame_id is necessary in addition to the frame_id
# in the Header to communicate the full reference for the transform
# in a self contained message.

# The frame id in the header is used as the reference frame of this transform.
std_msgs/Header header

# The frame id of the child frame to which this transform points.
string child_frame_id

# Translation and rotation in 3-dimensions of child_frame_id from header.frame_id.
Transform transform
"""

_MSG["tf2_msgs/TFMessage"] = """\
geometry_msgs/TransformStamped[] transforms
"""

_MSG["sensor_msgs/LaserScan"] = """\
# Single scan from a planar laser range-finder
#
# If you have another ranging device with different behavior (e.g. a sonar
# array), please find or create a different message, since applications
# will make fairly laser-specific assumptions about this data

std_msgs/Header header # timestamp in the header is the acquisition time of
                             # the first ray in the scan.
                             #
                             # in frame frame_id, angles are measured around
                             # the positive Z axis (counterclockwise, if Z is up)
                             # with zero angle being forward along the x axis

float32 angle_min            # start angle of the scan [rad]
float32 angle_max            # end angle of the scan [rad]
float32 angle_increment      # angular distance between measurements [rad]

float32 time_increment       # time between measurements [seconds] - if your scanner
                             # is moving, this will be used in interpolating position
                             # of 3d points
float32 scan_time            # time between scans [seconds]

float32 range_min            # minimum range value [m]
float32 range_max            # maximum range value [m]

float32[] ranges             # range data [m]
                             # (Note: values < range_min or > range_max should be discarded)
float32[] intensities        # intensity data [device-specific units].  If your
                             # device does not provide intensities, please leave
                             # the array empty.
"""

_MSG["sensor_msgs/CompressedImage"] = """\
# This message contains a compressed image.

std_msgs/Header header # Header timestamp should be acquisition time of image
                             # Header frame_id should be optical frame of camera
                             # origin of frame should be optical center of cameara
                             # +x should point to the right in the image
                             # +y should point down in the image
                             # +z should point into to plane of the image

string format                # Specifies the format of the data
                             # Acceptable values differ by the image transport used:
                             # - compressed_image_transport:
                             #     ORIG_PIXFMT; CODEC compressed [COMPRESSED_PIXFMT]
                             #   where:
                             #   - ORIG_PIXFMT is pixel format of the raw image, i.e.
                             #     the content of sensor_msgs/Image/encoding with
                             #     values from include/sensor_msgs/image_encodings.h
                             #   - CODEC is one of [jpeg, png, tiff]
                             #   - COMPRESSED_PIXFMT is only appended for color images
                             #     and is the pixel format used by the compression
                             #     algorithm. Valid values for jpeg encoding are:
                             #     [bgr8, rgb8]. Valid values for png encoding are:
                             #     [bgr8, rgb8, bgr16, rgb16].
                             #   If the field is empty or does not correspond to the
                             #   above pattern, the image is treated as bgr8 or mono8
                             #   jpeg image (depending on the number of channels).
                             # - compressed_depth_image_transport:
                             #     ORIG_PIXFMT; compressedDepth CODEC
                             #   where:
                             #   - ORIG_PIXFMT is pixel format of the raw image, i.e.
                             #     the content of sensor_msgs/Image/encoding with
                             #     values from include/sensor_msgs/image_encodings.h
                             #     It is usually one of [16UC1, 32FC1].
                             #   - CODEC is one of [png, rvl]
                             #   If the field is empty or does not correspond to the
                             #   above pattern, the image is treated as png image.
                             # - Other image transports can store whatever values they
                             #   need for successful decoding of the image. Refer to
                             #   documentation of the other transports for details.

uint8[] data                 # Compressed image buffer
"""

_MSG["nav_msgs/MapMetaData"] = """\
# This hold basic information about the characteristics of the OccupancyGrid

# The time at which the map was loaded
builtin_interfaces/Time map_load_time

# The map resolution [m/cell]
float32 resolution

# Map width [cells]
uint32 width

# Map height [cells]
uint32 height

# The origin of the map [m, m, rad].  This is the real-world pose of the
# bottom left corner of cell (0,0) in the map.
geometry_msgs/Pose origin
"""

_MSG["nav_msgs/OccupancyGrid"] = """\
# This represents a 2-D grid map
std_msgs/Header header

# MetaData for the map
MapMetaData info

# The map data, in row-major order, starting with (0,0).\x20
# Cell (1, 0) will be listed second, representing the next cell in the x direction.\x20
# Cell (0, 1) will be at the index equal to info.width, followed by (1, 1).
# The values inside are application dependent, but frequently,\x20
# 0 represents unoccupied, 1 represents definitely occupied, and
# -1 represents unknown.\x20
int8[] data
"""

_MSG["nav_msgs/Path"] = """\
# An array of poses that represents a Path for a robot to follow.

# Indicates the frame_id of the path.
std_msgs/Header header

# Array of poses to follow.
geometry_msgs/PoseStamped[] poses
"""

_MSG["visualization_msgs/UVCoordinate"] = """\
# Location of the pixel as a ratio of the width of a 2D texture.
# Values should be in range: [0.0-1.0].
float32 u
float32 v
"""

_MSG["visualization_msgs/MeshFile"] = """\
# Used to send raw mesh files.

# The filename is used for both debug purposes and to provide a file extension
# for whatever parser is used.
string filename

# This stores the raw text of the mesh file.
uint8[] data
"""

_MSG["visualization_msgs/Marker"] = """\
# See:
#  - http://www.ros.org/wiki/rviz/DisplayTypes/Marker
#  - http://www.ros.org/wiki/rviz/Tutorials/Markers%3A%20Basic%20Shapes
#
# for more information on using this message with rviz.

int32 ARROW=0
int32 CUBE=1
int32 SPHERE=2
int32 CYLINDER=3
int32 LINE_STRIP=4
int32 LINE_LIST=5
int32 CUBE_LIST=6
int32 SPHERE_LIST=7
int32 POINTS=8
int32 TEXT_VIEW_FACING=9
int32 MESH_RESOURCE=10
int32 TRIANGLE_LIST=11
int32 ARROW_STRIP=12 # Currently unimplemented

int32 ADD=0
int32 MODIFY=0
int32 DELETE=2
int32 DELETEALL=3

# Header for timestamp and frame id.
std_msgs/Header header
# Namespace in which to place the object.
# Used in conjunction with id to create a unique name for the object.
string ns
# Object ID used in conjunction with the namespace for manipulating and deleting the object later.
int32 id
# Type of object.
int32 type
# Action to take; one of:
#  - 0 add/modify an object
#  - 1 (deprecated)
#  - 2 deletes an object (with the given ns and id)
#  - 3 deletes all objects (or those with the given ns if any)
int32 action
# Pose of the object with respect the frame_id specified in the header.
geometry_msgs/Pose pose
# Scale of the object; 1,1,1 means default (usually 1 meter square).
geometry_msgs/Vector3 scale
# Color of the object; in the range: [0.0-1.0]
std_msgs/ColorRGBA color
# How long the object should last before being automatically deleted.
# 0 indicates forever.
builtin_interfaces/Duration lifetime
# If this marker should be frame-locked, i.e. retransformed into its frame every timestep.
bool frame_locked

# Only used if the type specified has some use for them (eg. POINTS, LINE_STRIP, ARROW_STRIP, etc.)
geometry_msgs/Point[] points
# Only used if the type specified has some use for them (eg. POINTS, LINE_STRIP, etc.)
# The number of colors provided must either be 0 or equal to the number of points provided.
# NOTE: alpha is not yet used
std_msgs/ColorRGBA[] colors

# Texture resource is a special URI that can either reference a texture file in
# a format acceptable to (resource retriever)[https://index.ros.org/p/resource_retriever/]
# or an embedded texture via a string matching the format:
#   "embedded://texture_name"
string texture_resource
# An image to be loaded into the rendering engine as the texture for this marker.
# This will be used iff texture_resource is set to embedded.
sensor_msgs/CompressedImage texture
# Location of each vertex within the texture; in the range: [0.0-1.0]
UVCoordinate[] uv_coordinates

# Only used for text markers
string text

# Only used for MESH_RESOURCE markers.
# Similar to texture_resource, mesh_resource uses resource retriever to load a mesh.
# Optionally, a mesh file can be sent in-message via the mesh_file field. If doing so,
# use the following format for mesh_resource:
#   "embedded://mesh_name"
string mesh_resource
MeshFile mesh_file
bool mesh_use_embedded_materials
"""

_MSG["visualization_msgs/MarkerArray"] = """\
Marker[] markers
"""

_MSG["rcl_interfaces/Log"] = """\
##
## Severity level constants
##\x20
## These logging levels follow the Python Standard
## https://docs.python.org/3/library/logging.html#logging-levels
## And are implemented in rcutils as well
## https://github.com/ros2/rcutils/blob/35f29850064e0c33a4063cbc947ebbfeada11dba/include/rcutils/logging.h#L164-L172
## This leaves space for other standard logging levels to be inserted in the middle in the future,
## as well as custom user defined levels.
## Since there are several other logging enumeration standard for different implementations,
## other logging implementations may need to provide level mappings to match their internal \
implementations.
##

# Debug is for pedantic information, which is useful when debugging issues.
byte DEBUG=10

# Info is the standard informational level and is used to report expected
# information.
byte INFO=20

# Warning is for information that may potentially cause issues or possibly unexpected
# behavior.
byte WARN=30

# Error is for information that this node cannot resolve.
byte ERROR=40

# Information about a impending node shutdown.
byte FATAL=50

##
## Fields
##

# Timestamp when this message was generated by the node.
builtin_interfaces/Time stamp

# Corresponding log level, see above definitions.
uint8 level

# The name representing the logger this message came from.
string name

# The full log message.
string msg

# The file the message came from.
string file

# The function the message came from.
string function

# The line in the file the message came from.
uint32 line
"""

_MSG["youbot_logs/MapState"] = """\
# Exact internal state of the youbot_logs occupancy grid: the raw int16 log-odds levels.
# A level l is the probability p = 1 / (1 + exp(-l * logodds_scale)); 0 = p 0.5 = unknown.

std_msgs/Header header

# Scans integrated so far.
uint32 scans_inserted

# GPS position of the map centre (the first GPS reading) [m].
float64 origin_x
float64 origin_y

# Side of the square map [m] and its resolution [cells/m].
float64 size_m
uint32 cells_per_m

# Log-odds per level: logit(0.999) / 32767.
float64 logodds_scale

# Grid size [cells].
uint32 width
uint32 height

# Row-major [iy, ix], row 0 = lowest y; width * height levels.
int16[] logodds
"""

_MSG["youbot_logs/SessionCheckpoint"] = """\
# The youbot_logs closed loop's whole state at the start of one control step (a branch resumes
# from it). Data only: state is JSON, data the raw array buffers it points into (the schema is
# documented in youbot_logs/recorder/checkpoint.py and docs/log-format.md).

std_msgs/Header header

# Version of the state schema.
uint32 version

# The control step the state is at (sim time = step * sim.dt).
uint32 step

# CRC-32 of the UTF-8 bytes of state followed by data.
uint32 crc32

# The state as JSON.
string state

# Array buffers, back to back (offsets and sizes in state).
uint8[] data
"""

MSG_TEXTS: Mapping[str, str] = MappingProxyType(_MSG)
"""The .msg text of every type, keyed ``pkg/Type``."""

# rosbag2's MSG_FIELD_TYPE_REGEX: the field type at the start of a line.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = frozenset(
    {
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    }
)


def short_name(type_name: str) -> str:
    """``pkg/msg/Type`` -> ``pkg/Type`` (``pkg/Type`` is returned unchanged)."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return f"{parts[0]}/{parts[2]}"
    if len(parts) == 2:
        return type_name
    raise LogError(f"not a ROS 2 message type name: {type_name!r}")


def dependencies(type_name: str) -> list[str]:
    """Direct dependencies of a type (``pkg/Type``), sorted, as rosbag2 finds them."""
    name = short_name(type_name)
    pkg = name.split("/")[0]
    deps: set[str] = set()
    for m in _FIELD_TYPE.finditer(_text(name)):
        t = m.group(1)
        if t in _PRIMITIVES:
            continue
        deps.add(t if "/" in t else f"{pkg}/{t}")
    return sorted(deps)


def _text(name: str) -> str:
    try:
        return _MSG[name]
    except KeyError:
        raise LogError(f"no message definition for {name!r}") from None


def full_definition(type_name: str) -> str:
    """The complete ``ros2msg`` definition of ``type_name`` (``pkg/msg/Type`` or ``pkg/Type``)."""
    seen: set[str] = set()

    def append(name: str) -> str:
        out = _text(name)
        for dep in dependencies(name):
            if dep not in seen:
                seen.add(dep)
                out += f"\n{SEPARATOR}\nMSG: {dep}\n" + append(dep)
        return out

    return append(short_name(type_name))


def full_name(type_name: str) -> str:
    """``pkg/Type`` -> ``pkg/msg/Type``."""
    pkg, _, typ = short_name(type_name).partition("/")
    return f"{pkg}/msg/{typ}"


SCHEMAS: Mapping[str, str] = MappingProxyType(
    {full_name(n): full_definition(n) for n in sorted(_MSG)}
)
"""Full concatenated definition of every type, keyed ``pkg/msg/Type``."""


__all__ = [
    "DISTRO",
    "MSG_TEXTS",
    "SCHEMAS",
    "SEPARATOR",
    "dependencies",
    "full_definition",
    "full_name",
    "short_name",
]
