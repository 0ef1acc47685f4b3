"""The HTTP surface: dependencies, error mapping and one router per resource."""
