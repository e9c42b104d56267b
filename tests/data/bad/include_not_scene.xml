<scene version="3.0.0">
    <include filename="fragments/shape_root.xml"/>
</scene>
